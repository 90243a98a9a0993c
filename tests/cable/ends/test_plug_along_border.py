"""A plug lying along the picture's border, within two cable widths of it, that the
cable's mask missed: the look-ahead beyond the tip narrows on the border's side only,
where a patch as wide on both sides ran out of the picture a few pixels past the tip."""

from __future__ import annotations

import math

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _one_sided, _patch_grid


def test_a_plug_along_the_lower_border_is_found(bench_cable_scene, end_near):
    # the clutter condition (index 5) of seed 14, image 53: a white plug on a grey table,
    # its axis 0.1 rad off the border 25 px below it; the patch 2 widths + 2 px each side
    # reached past the border after 6 px, and the end fell 19 px short, on the cable's tip
    scene = bench_cable_scene(14, 5, 53, "normal", distractors=(3, 8))
    result = estimate_grasps(scene.image)
    assert result
    true_end = scene.ends_uv[int(np.argmax(scene.ends_uv[:, 1]))]  # the lower one
    end = end_near(result, true_end)
    assert np.hypot(*(end.end_uv - true_end)) < 5.0
    assert np.all(np.isfinite(end.connector_uv))  # the plug, not a bare end


def test_the_border_side_narrows_and_the_patch_fits():
    w, h, want, wide, least = 640, 480, 60, 24, 13
    a = math.radians(174.0)  # along the lower border, slanting down towards it
    ax, ay = math.cos(a), math.sin(a)
    tx, ty = 222.7, 454.2
    half, below, length = _one_sided(tx, ty, ax, ay, w, h, want, wide, least)
    # the normal (-ay, ax) points up, away from the border: the rows below the axis
    # (towards the border) narrow, the others stay wide
    assert half == wide and least <= below < wide
    assert length == want
    _, my, inside = _patch_grid(tx, ty, ax, ay, length, half, w, h, below)
    assert inside and my.shape == (below + half + 1, length + 1)
    assert float(my.max()) > h - 1 - 3.0  # as wide as fits: within a few px of the border
    # one row wider on the border's side leaves the picture
    assert not _patch_grid(tx, ty, ax, ay, length, half, w, h, below + 1)[2]


def test_no_patch_where_even_the_least_side_leaves_the_picture():
    a = math.radians(180.0)
    # the tip 10 px above the lower border: a side of 13 rows is already outside there
    assert _one_sided(300.0, 469.0, math.cos(a), math.sin(a), 640, 480, 60, 24, 13)[2] == 0


def test_patch_grid_rows_below_the_axis_as_the_array_formula():
    rng = np.random.default_rng(70)
    for _ in range(200):
        tip = rng.uniform(0.0, 100.0, 2)
        a = rng.uniform(0.0, 2.0 * np.pi)
        axis = np.array([np.cos(a), np.sin(a)])
        length, half, below = (int(v) for v in rng.integers(0, 30, 3))
        along = np.arange(0, length + 1, dtype=np.float32)
        across = np.arange(-below, half + 1, dtype=np.float32)
        mx = (tip[0] + along[None, :] * axis[0] - across[:, None] * axis[1]).astype(np.float32)
        my = (tip[1] + along[None, :] * axis[1] + across[:, None] * axis[0]).astype(np.float32)
        gx, gy, _ = _patch_grid(float(tip[0]), float(tip[1]), float(axis[0]), float(axis[1]),
                                length, half, 100, 100, below)
        np.testing.assert_array_equal(gx, mx)
        np.testing.assert_array_equal(gy, my)
