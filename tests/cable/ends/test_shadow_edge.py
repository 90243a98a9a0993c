"""A colour run at a bare end that is a shadow's edge across the cable, not a plug: the
table beside the run is darker (or lighter) than beside the cable behind it by as much
as the cable is; a plug leaves the table beside it as it is."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import GraspOptions, find_connector

TABLE = np.array([150.0, 160.0, 170.0])
CABLE = np.array([60.0, 160.0, 210.0])


def _connector(image, mask, line):
    return find_connector(mask, image, line, 10.0, CABLE * 0.55, GraspOptions(),
                          table_color=TABLE)


def test_a_shadows_edge_across_a_bare_end_is_no_connector():
    # the tip lies in the light, the cable behind it in the shadow: its lit last 15 px
    # differ from the (shaded) cable by a sharp step of colour, as a plug would
    image = np.empty((480, 640, 3))
    image[:] = TABLE * 0.55
    image[235:245, 100:381] = CABLE * 0.55
    image[:, 366:] /= 0.55  # the lit side: the tip's last 15 px and the table around
    image = cv2.GaussianBlur(np.clip(image, 0, 255).astype(np.uint8), (0, 0), 0.8)
    mask = np.zeros((480, 640), bool)
    mask[235:245, 100:381] = True
    line = np.column_stack([np.arange(380.0, 100.0, -4.0), np.full(70, 239.5)])
    con = _connector(image, mask, line)
    assert not con.found
    assert abs(con.end_uv[0] - 380.5) <= 1.5


def test_a_plug_on_an_evenly_lit_table_is_still_found():
    image = np.empty((480, 640, 3))
    image[:] = TABLE * 0.55
    image[235:245, 100:381] = CABLE * 0.55
    image[235:245, 366:381] = (90.0, 40.0, 200.0)  # a red plug, the cable's width
    image = cv2.GaussianBlur(np.clip(image, 0, 255).astype(np.uint8), (0, 0), 0.8)
    mask = np.zeros((480, 640), bool)
    mask[235:245, 100:381] = True
    line = np.column_stack([np.arange(380.0, 100.0, -4.0), np.full(70, 239.5)])
    con = _connector(image, mask, line)
    assert con.found and con.cue == "colour"
    assert abs(con.connector_uv[0] - 373.0) <= 2.0


def test_the_bench_shadow_edges_at_bare_ends(bench_cable_scene, end_near):
    # bench draws, shadow (condition 4): seed 0 image 42 and seed 3 image 73, each a
    # bare end whose last stretch lies across a shadow's edge, read as a plug
    for seed, index in ((0, 42), (3, 73)):
        scene = bench_cable_scene(seed, 4, index, "shadow")
        result = estimate_grasps(scene.image)
        bare = [k for k in range(2) if not np.isfinite(scene.connector_uv[k, 0])]
        assert bare
        for k in bare:
            end = end_near(result, scene.ends_uv[k])
            assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
            assert not end.has_connector
