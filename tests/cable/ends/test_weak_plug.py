"""A plug whose colour differs from the cable's by under the colour step (a grey plug on a
white cable washed out by strong light), whose mask is no wider than the cable: found
from half the step where its run is steady, ends in a sharp seam and is 1.5 cable widths
long (a bare tip's shaded end face can differ by as much over a width)."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps


def test_a_grey_plug_on_a_white_cable_in_strong_light(bench_cable_scene, end_near):
    # high light (condition 2), seed 6, image 4: the plug differs from the washed-out
    # cable by 25-35 levels, under 3/4 of the colour step (45) that the fallback asked,
    # and its mask is only its ridge, narrower than the cable; its tip was found, its
    # connector not
    scene = bench_cable_scene(6, 2, 4, "high")
    result = estimate_grasps(scene.image)
    got = end_near(result, scene.ends_uv[1])
    assert np.hypot(*(got.end_uv - scene.ends_uv[1])) < 3.0
    assert np.hypot(*(got.connector_uv - scene.connector_uv[1])) < 5.0


def test_a_bare_tip_is_not_a_weak_plug(bench_cable_scene, end_near):
    # the clutter condition (index 5) of seed 21, image 64: the bare tip at (469, 193)
    # differs from the cable by half the step over some 8 px, a width; it took a plug
    # centred 4 px from the tip where the weak cue asked no more length than strong ones
    scene = bench_cable_scene(21, 5, 64, "normal", distractors=(3, 8))
    result = estimate_grasps(scene.image)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - np.array([469.0, 193.0])).T)))
    assert np.isnan(scene.connector_uv[k, 0])  # a bare end in truth
    got = end_near(result, scene.ends_uv[k])
    assert np.hypot(*(got.end_uv - scene.ends_uv[k])) < 5.0
    assert np.isnan(got.connector_uv[0])
