"""A plug the cable's mask missed, on a clouded table: beside it the table departs from
the plane fitted to the patch's border by more than the low threshold, so the plug's runs
across the axis reach the patch's sides; at half the contrast on the axis just past the
tip they are the plug's own."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps


def test_the_bench_plug_on_a_clouded_table_is_found(bench_cable_scene, end_near):
    # bench draw: normal light (condition 0), seed 21, image 89, end B: a dark grey plug
    # on a brown, clouded table, left out of the mask
    scene = bench_cable_scene(21, 0, 89, "normal")
    result = estimate_grasps(scene.image)
    end = end_near(result, scene.ends_uv[1])
    assert np.hypot(*(end.end_uv - scene.ends_uv[1])) < 5.0
    assert np.hypot(*(end.connector_uv - scene.connector_uv[1])) < 5.0
