"""Trace failures in tight loops on simulated scenes: a bend of about one and a half cable
widths radius cut at a slant reads as wide, is taken for a crossing, and the trace goes
straight on off the cable and ends there; and a retry with half steps that stays on the
cable lost to a trace that drifted off it for longer."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import CableOptions, angle_difference_deg, estimate_grasps
from sensorimotor.cable.trace import _Mask, _side_length
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene, true_grasps


def _scene(seed: int, condition: int, index: int, options: CableSceneOptions):
    """The bench's ``index``-th scene of a condition (its draws, in its order)."""
    rng = np.random.default_rng([seed, condition])
    for _ in range(index):
        simulate_cable_scene(rng, options)
    return simulate_cable_scene(rng, options)


@pytest.mark.parametrize(("seed", "condition", "index", "lighting", "checked"), [
    # a small loop next to the plug: end B's direction was 6.3 deg off (end A, in the
    # loop, is still lost: its trace takes the wrong branch at the loop's crossing)
    (3, 0, 92, "normal", (1,)),
    (1, 4, 22, "shadow", (0, 1)),
])
def test_dead_end_at_a_slanted_bend_is_retried_as_a_bend(
        seed: int, condition: int, index: int, lighting: str, checked: tuple) -> None:
    # bench scenes where a window cut a tight bend at a slant, read it as a crossing and
    # went on straight, off the cable: the checked true ends must now be found (tip
    # within 5 px, direction within 5 deg)
    scene = _scene(seed, condition, index, CableSceneOptions(lighting=lighting))
    opts = CableOptions()
    truth = true_grasps(scene, opts.grasp.grasp_distance_px)
    result = estimate_grasps(scene.image, opts)
    assert result
    found = np.array([e.end_uv for e in result.ends])
    for k in checked:
        j = int(np.argmin(np.hypot(*(found - scene.ends_uv[k]).T)))
        assert float(np.hypot(*(found[j] - scene.ends_uv[k]))) <= 5.0
        assert angle_difference_deg(result.ends[j].cable_angle_deg, truth.angle_deg[k]) <= 5.0


def test_side_length_counts_steps_on_the_mask_and_the_tip() -> None:
    mask = np.zeros((20, 40), dtype=bool)
    mask[8:12, :] = True  # a strip along v = 8..11
    m = _Mask(mask, 4)
    # 10 px along the strip, a step to a point off it (not counted), 8 px back onto it
    # (counted), then a step to a tip off the strip (counted: a tip may lie past the end)
    points = [(10.0, 10.0), (20.0, 2.0), (20.0, 10.0), (25.0, 2.0)]
    assert m.at(*points[0]) and not m.at(*points[1]) and not m.at(*points[3])
    tip = float(np.hypot(5.0, 8.0))
    assert abs(_side_length(m, points, 0.0, 10.0) - (10.0 + 8.0 + tip)) < 1e-9
