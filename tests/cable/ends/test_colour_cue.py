"""A connector's colour cue reads three pixels across the cable (where its run is at
least 3 px wide), not the one nearest the re-centred sample: that pixel jumps across the
cable's shading from one sample to the next, so that a shaded bare end read as coloured
(a plug found where there is none) and a washed-out plug as not (a plug missed)."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import estimate_grasps


@pytest.mark.parametrize(("seed", "index", "tip"), [
    # bench draws, shadow (condition 4): a bare tip in a shadow's rim, read as a plug
    # 6 px long (seed 8, image 61) and 4 px long (seed 2, image 14)
    (8, 61, (540.3, 84.7)),
    (2, 14, (614.3, 95.5)),
])
def test_a_shaded_bare_end_has_no_connector(bench_cable_scene, end_near, seed, index, tip):
    scene = bench_cable_scene(seed, 4, index, "shadow")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - tip).T)))
    assert not np.isfinite(scene.connector_uv[k, 0])  # (the truth: bare)
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
    assert not end.has_connector


@pytest.mark.parametrize(("seed", "index", "tip"), [
    # bench draws, high light (condition 2): a plug washed out towards the cable's colour,
    # missed (seed 15, image 7; seed 11, image 67)
    (15, 7, (60.8, 306.4)),
    (11, 67, (473.2, 160.3)),
])
def test_a_washed_out_plug_is_found(bench_cable_scene, end_near, seed, index, tip):
    scene = bench_cable_scene(seed, 2, index, "high")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - tip).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
