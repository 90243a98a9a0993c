"""The end's outward sense past a connector: from the cable behind the connector to the
connector's own samples. The trace may hook round inside a wide plug, out to a corner of
its face or a spur of its mask there; read from its tip, the sense came out backwards,
and the tip was marched back down the cable."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import GraspOptions, find_connector

TABLE = (60, 110, 130)
CABLE = (40, 200, 220)
PLUG = (235, 235, 235)


def test_a_trace_hooked_round_to_a_spur_at_a_plugs_corner():
    # a cable 8 px wide along v = 236..243 up to u = 400, a white plug 24 px wide from
    # there to its face at u = 430, and a spur of mask above the plug's back; the trace
    # comes along the cable to the face, hooks round up it and back along the plug's
    # upper side, and ends on the spur
    image = np.full((480, 640, 3), TABLE, np.uint8)
    cv2.rectangle(image, (100, 236), (400, 243), CABLE, thickness=cv2.FILLED)
    cv2.rectangle(image, (401, 228), (430, 251), PLUG, thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    mask = np.zeros((480, 640), bool)
    mask[236:244, 100:401] = True
    mask[228:252, 401:431] = True
    mask[222:228, 402:408] = True  # the spur, above the plug's back
    # (from the tip: back along the plug's upper side, down its face, and home)
    line = np.vstack([[[405.0, 224.0], [415.0, 229.0], [426.0, 230.0], [427.0, 236.0],
                       [420.0, 239.5], [410.0, 239.5]],
                      np.column_stack([np.arange(402.0, 100.0, -4.0), np.full(76, 239.5)])])
    con = find_connector(mask, image, line, 8.0, np.array(CABLE, float), GraspOptions(),
                         table_color=np.array(TABLE, float))
    assert con.found
    # the face's middle (before: marched 126 px back down the cable, to u = 304)
    assert np.hypot(*(con.end_uv - (430.5, 239.5))) <= 2.0
    assert np.hypot(*(con.connector_uv - (415.5, 239.5))) <= 2.5


def test_the_bench_white_plug_with_a_spur(bench_cable_scene, end_near):
    # bench draw: normal light (condition 0), seed 5, image 67, end A: a white plug on a
    # yellow cable, the trace hooked round to a spur at its face's corner; the end came
    # out at the spur, 16.5 px off (the connector found, 67 px back down the cable, and
    # dropped as a refinement gone astray)
    scene = bench_cable_scene(5, 0, 67, "normal")
    truth = scene.ends_uv[0]
    end = end_near(estimate_grasps(scene.image), truth)
    assert np.hypot(*(end.end_uv - truth)) < 5.0
    assert np.hypot(*(end.connector_uv - scene.connector_uv[0])) < 5.0
