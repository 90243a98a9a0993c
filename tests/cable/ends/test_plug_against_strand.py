"""A plug lying against another strand: closing the mask across the end's direction (to
join a plug split in two prongs) joins the strand to the plug's inner part, and the run
reads on along the strand, past the plug by more than a width. Where the closing left
the tip where it was and read the plug over a width longer than the plain mask did, the
plain mask's plug is kept; where it moved the tip out, it joined the prongs."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import estimate_grasps


@pytest.mark.parametrize(("seed", "condition", "lighting", "index", "truth"), [
    # bench draws: a blue plug with a light stripe against the white cable's other
    # strand (high light), the run read 47 px for a 21 px plug
    (3, 2, "high", 6, (609.9, 83.6)),
    # a black plug beside a loop of its orange cable (clutter)
    (2, 5, "normal", 49, (69.4, 313.9)),
])
def test_the_bench_plugs_against_a_strand(bench_cable_scene, end_near, seed, condition,
                                          lighting, index, truth):
    scene = bench_cable_scene(seed, condition, index, lighting,
                              (3, 8) if condition == 5 else None)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - truth).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0


@pytest.mark.parametrize(("seed", "condition", "lighting", "index", "truth"), [
    # where the closing joined a plug's prongs and moved the tip out (shadow, high light)
    (6, 4, "shadow", 69, (430.6, 158.7)),
    (14, 2, "high", 62, (59.6, 405.3)),
])
def test_the_closed_mask_still_wins_where_it_moved_the_tip(bench_cable_scene, end_near,
                                                           seed, condition, lighting,
                                                           index, truth):
    scene = bench_cable_scene(seed, condition, index, lighting)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - truth).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
