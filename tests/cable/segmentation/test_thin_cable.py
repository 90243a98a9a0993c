"""A thin cable on a strongly clouded table under strong light: it covers too few
pixels to make the background residue's histogram bimodal (Otsu's eta just under the
least), yet Otsu's split of it is right. Where every binarisation failed, that split is
taken once more at a lower eta, for a blob as long as a cable across the picture."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import CableOptions, NoCable, SegmentOptions, estimate_grasps, segment_cable
from sensorimotor.sim.cables import CableSceneOptions, simulate_table_scene

# (seed, index) of the bench's high-light draws (condition 2) that were "no cable found"
THIN_ON_CLOUDS = [(1, 72), (5, 9), (5, 16)]


@pytest.mark.parametrize(("seed", "index"), THIN_ON_CLOUDS)
def test_a_thin_cable_on_a_clouded_table_is_found(bench_cable_scene, seed, index):
    scene = bench_cable_scene(seed, 2, index, "high")
    off = CableOptions(segment=SegmentOptions(thin_cable_eta=SegmentOptions().min_eta))
    refused = estimate_grasps(scene.image, off)
    assert isinstance(refused, NoCable)
    assert "background: histogram not bimodal" in refused.reason
    found = estimate_grasps(scene.image)
    assert found, found
    assert found.segmentation.method == "background"
    pred = np.array([e.end_uv for e in found.ends])
    # each true end has a found end within 5 px (either order)
    errors = np.hypot(*(pred[:, None, :] - scene.ends_uv[None, :, :]).transpose(2, 0, 1))
    assert errors.min(axis=0).max() < 5.0


def test_a_short_blob_on_a_shadowed_table_stays_no_cable():
    # bare table 20 of the bench's shadow draw of seed 3 (condition 4 + 100): at the lower
    # eta the split gives a shadow's rim 106 px long, which passes the checks against the
    # table but is shorter than half the picture's shorter side
    rng = np.random.default_rng([3, 104])
    options = CableSceneOptions(lighting="shadow")
    for _ in range(20):
        simulate_table_scene(rng, options)
    table = simulate_table_scene(rng, options)
    result = segment_cable(table)
    assert isinstance(result, NoCable)
    assert "thin-cable retry (eta >= 0.47): the blob is" in result.reason
    assert "(needs 240)" in result.reason
    no_guard = segment_cable(table, SegmentOptions(thin_cable_length_per_px=0.0))
    assert no_guard, "without the length guard the rim is taken: the test could not fail"


def test_the_retry_runs_only_after_a_bimodality_refusal():
    # a flat grey picture: the background refusal is not about eta, so no retry is tried
    flat = np.full((120, 160, 3), 128, np.uint8)
    result = segment_cable(flat)
    assert isinstance(result, NoCable)
    assert "thin-cable retry" not in result.reason


@pytest.mark.parametrize(("name", "value"), [("thin_cable_eta", -0.1), ("thin_cable_eta", 1.5),
                                             ("thin_cable_eta", float("nan")),
                                             ("thin_cable_length_per_px", -1.0),
                                             ("thin_cable_length_per_px", float("nan"))])
def test_bad_thin_cable_options_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        SegmentOptions(**{name: value})
