"""A trace from a free tip may go straight through a crossing where the trace it is to
replace took a loop round to it: the loop left out can be a third of the cable, so that
trace is taken where it is at least 0.6 times as long (not 0.8), still only where it
leaves no strand out that ends free and misses no tip past its ends."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import estimate_grasps


@pytest.mark.parametrize(("seed", "index", "far_end"), [
    # bench draws, shadow (condition 4): seed 9, image 31: the trace kept ran round the
    # loop and stopped inside it, 140 px from the white plug's tip; the trace from the
    # free tip there, 0.75 times as long, was refused
    (9, 31, (588.0, 188.4)),
    # seed 10, image 20: the same, 91 px off
    (10, 20, (468.0, 259.0)),
])
def test_the_bench_traces_that_ended_inside_a_loop(bench_cable_scene, end_near, seed, index,
                                                   far_end):
    scene = bench_cable_scene(seed, 4, index, "shadow")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - far_end).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0

