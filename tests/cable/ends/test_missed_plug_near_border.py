"""A plug the mask missed, past a tip near the picture's border: the look-ahead there is
cut short (its rows beside the axis leave the picture) and may end on the plug. The
table's plane is then fitted to its sides only, and where a plug-like run reaches the
look-ahead's end, it looks once more with one side narrowed, which reaches further."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _plane_design


def test_the_plane_leaves_the_far_columns_out_where_asked():
    flat, design = _plane_design(9, 12, False)
    rows, cols = np.divmod(flat, 12)
    assert set(rows.tolist()) == {0, 1, 2, 6, 7, 8}
    assert cols.max() == 11 and np.all((rows <= 2) | (rows >= 6))  # (the sides' rows only)
    flat_all, _ = _plane_design(9, 12)
    extra = np.setdiff1d(flat_all, flat)
    assert np.all(extra % 12 >= 9) and extra.size == 3 * 3  # the last three columns' middle
    assert design.shape == (flat.size, 3)


def test_the_bench_plug_beyond_a_tip_near_the_border(bench_cable_scene, end_near):
    # bench draw, gradient (condition 3), seed 1, image 50: a blue plug on a yellow cable
    # 25 px from the bottom border, mostly off the mask; the look-ahead ran 16 px, the plug
    # is 19 px long, and the plug's far columns in the plane's fit raised its noise to 46
    scene = bench_cable_scene(1, 3, 50, "gradient")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (542.2, 454.5)).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
