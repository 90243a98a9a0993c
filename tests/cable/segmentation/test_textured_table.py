"""A textured table with no cable on it is "no cable found": Otsu splits any histogram
in two, and the table's grain or clouding then gives elongated blobs, which stand out
from the table by a few times its own spread where a cable stands out by far more."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import (
    NoCable,
    SegmentOptions,
    blob_contrast,
    estimate_grasps,
    segment_cable,
)
from sensorimotor.sim.cables import (
    CableSceneOptions,
    render_cable,
    simulate_cable_scene,
    simulate_table_scene,
)


def test_a_bar_stands_out_from_a_noisy_table_and_a_faint_streak_does_not():
    rng = np.random.default_rng(3)
    table = rng.normal(100.0, 4.0, (240, 320))
    mask = np.zeros((240, 320), bool)
    mask[100:108, 40:280] = True
    bar = table.copy()
    bar[mask] += 60.0  # 15 times the table's standard deviation
    streak = table.copy()
    streak[mask] += 6.0  # 1.5 times
    as_u8 = lambda a: np.clip(np.round(a), 0, 255).astype(np.uint8)  # noqa: E731
    # 60 levels over 1.4826 times the table's median absolute deviation (3 grey levels
    # once rounded) plus half a level
    assert blob_contrast(as_u8(bar), mask) == pytest.approx(60.0 / (1.4826 * 3 + 0.5), rel=0.05)
    assert blob_contrast(as_u8(streak), mask) < 2.5


@pytest.mark.parametrize("lighting", ["normal", "low", "gradient"])
def test_table_scenes_without_a_cable_are_no_cable(lighting):
    rng = np.random.default_rng([8, 0])
    for _ in range(12):
        result = estimate_grasps(simulate_table_scene(rng, CableSceneOptions(lighting=lighting)))
        assert isinstance(result, NoCable), f"a cable found on a bare table ({lighting})"


def test_the_texture_refusal_is_in_the_reason():
    # the first bare normal-light table of this draw whose grain Otsu split into a blob
    rng = np.random.default_rng([8, 0])
    reasons = [str(segment_cable(simulate_table_scene(rng))) for _ in range(12)]
    assert any("times the table's own spread" in r for r in reasons)
    # with the check off, the grain is taken for a cable: what the check is for
    rng = np.random.default_rng([8, 0])
    off = SegmentOptions(min_contrast_to_texture=0.0, min_edge_sharpness=0.0)
    assert any(segment_cable(simulate_table_scene(rng), off) for _ in range(12))


def test_the_cables_of_the_bench_scenes_pass_the_check():
    rng = np.random.default_rng([0, 1])  # low light: the faintest cables
    for _ in range(10):
        scene = simulate_cable_scene(rng, CableSceneOptions(lighting="low"))
        assert estimate_grasps(scene.image)


def test_a_plain_rendered_bar_is_still_a_cable():
    image, _ = render_cable(np.array([[60.0, 120.0], [260.0, 120.0]]), 8)
    assert segment_cable(image)


@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_a_negative_or_nan_contrast_threshold_is_refused(value):
    with pytest.raises(ValueError, match="min_contrast_to_texture"):
        SegmentOptions(min_contrast_to_texture=value)


def test_the_table_scene_checks_its_generator():
    with pytest.raises(ValueError, match="rng"):
        simulate_table_scene(0)
