"""A sharp fall of a colour profile (a plug's seam onto the cable, or its far face) must
stay down behind it for a cable's width: all samples there but one under 0.4 of the
level before it, so that a single sample of noise (JPEG's, on a cable washed out by
strong light) does not hide the seam."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _sharp_step

# a plug's colour difference (about 35) over 16 samples, then the cable's own level
BEHIND = [8, 7, 0, 4, 0, 4, 0, 11, 3, 1, 2, 4, 3, 2]


def _profile(behind, tail=2):
    return np.array([55, 40, 36, 34, 34, 32, 35, 36, 36, 35, 36, 36, 33, 32, 32, 30]
                    + list(behind) + [tail] * 20, dtype=np.float64)


def test_the_fall_is_found_where_the_cable_stays_down():
    assert _sharp_step(_profile(BEHIND), 0, 40, 14.0, 14.0) >= 0


def test_one_sample_of_noise_behind_the_fall_does_not_hide_it():
    noisy = list(BEHIND)
    noisy[8] = 15  # 0.4 of the level (35-35.5) is 14-14.2: this sample is not under it
    assert _sharp_step(_profile(noisy), 0, 40, 14.0, 14.0) >= 0  # (before: -1)


def test_a_level_that_comes_back_is_no_fall():
    twice = list(BEHIND)
    twice[8] = twice[10] = 20  # two samples back over 0.4 of the level: not down
    assert _sharp_step(_profile(twice), 0, 40, 14.0, 14.0) == -1
    # and a dip of a few samples with the colour run going on behind it: no seam
    back = list(BEHIND)
    back[6:] = [30] * (len(back) - 6)
    assert _sharp_step(_profile(back, tail=30), 0, 40, 14.0, 14.0) == -1


def test_the_bench_plug_in_a_shadow(bench_cable_scene, end_near):
    # bench draw: shadow (condition 4), seed 6, image 74, end B: its plug was missed, a
    # sample of noise 0.4 of the plug's colour difference up behind its seam
    scene = bench_cable_scene(6, 4, 74, "shadow")
    truth = scene.ends_uv[1]
    end = end_near(estimate_grasps(scene.image), truth)
    assert np.hypot(*(end.end_uv - truth)) < 5.0
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[1])) < 5.0
