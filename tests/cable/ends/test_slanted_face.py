"""A wide plug whose far face is slanted to its axis: the sections next to the tip are
cut short by the face, narrower than the cable even, and widen steadily up to the
plug's width, so its run of wide samples starts half a width in and read shorter than
a cable width (a bare end). Its length counts from where the widening began."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _tip_run


def test_a_run_counts_from_where_a_slanted_face_starts_widening():
    s = np.arange(40.0)
    # the tip's sections 1 px wide, widening by 2-3 px a sample to the plug's 25 px at
    # sample 6, the plug to sample 17, then the 14 px cable
    width = np.array([1, 8, 11, 12, 15, 17, 21, 23, 25, 25, 24, 25, 25, 24, 25, 25, 24, 25]
                     + [14] * 22, dtype=float)
    flag = width > 1.4 * 14
    assert _tip_run(flag, s, 14, 14.0, 60.0) == (0, 0, False)  # 12 px: too short
    assert _tip_run(flag, s, 14, 14.0, 60.0, width) == (6, 18, False)  # 18 px from the tip
    # a bare tip before a crossing: its sections stop widening at the cable's width
    bare = np.array([1, 6, 10, 13, 14, 14, 14, 14, 25, 25, 24, 25, 25, 24, 25, 25, 14, 14]
                    + [14] * 22, dtype=float)
    flag = bare > 1.4 * 14
    assert _tip_run(flag, s, 14, 14.0, 60.0, bare) == (0, 0, False)


def test_the_bench_plug_with_a_slanted_face(bench_cable_scene, end_near):
    # bench draw, high light (condition 2), seed 13, image 48: a grey plug 25 px wide on
    # a 14 px black cable, its face slanted; the wide run began 6 samples in and was
    # 12 px long, the end read bare and its tip half a plug short
    scene = bench_cable_scene(13, 2, 48, "high")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (268.4, 394.5)).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
