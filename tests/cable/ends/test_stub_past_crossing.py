"""A bare tip just past a crossing: a short stub of cable beyond a strand it crosses,
often with a plug beyond that the mask missed. The end's axis and bend are read from
the cable behind the tip, where the crossing's wide runs lie; their centres lie on the
other strand, and the trace's own points (which go straight through a crossing) stand
in for them."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import GraspOptions, find_connector

TABLE = (120, 130, 140)
CABLE = (235, 235, 235)


def _stub_past_a_crossing(plug: bool):
    """A white cable, 10 px wide, coming from the right along v = 235..244 to its tip at
    u = 385, crossing just before it a strand that runs from (405, 260) up and to the
    left; beyond the tip, a dark plug (u 360..384) that the mask leaves out."""
    image = np.full((480, 640, 3), TABLE, np.uint8)
    mask = np.zeros((480, 640), np.uint8)
    for target in (image, mask):
        colour = CABLE if target is image else 1
        cv2.rectangle(target, (385, 235), (600, 244), colour, thickness=cv2.FILLED)
        cv2.line(target, (405, 260), (340, 150), colour, thickness=10)
    if plug:
        cv2.rectangle(image, (360, 233), (384, 247), (40, 40, 40), thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    # the trace from the stub's tip, straight through the crossing and on to the right
    line = np.column_stack([np.arange(386.0, 600.0, 3.0), np.full(72, 240.0)])
    return image, mask.astype(bool), line


def _bare_end(image, mask, line):
    # (read as a bare end, as the pipeline reads it again where the "connector" found
    # at first, the crossing's wide run, lies on another stretch of the trace)
    return find_connector(mask, image, line, 10.0, np.array(CABLE, float), GraspOptions(),
                          table_color=np.array(TABLE, float), bare=True)


def test_a_bare_stub_past_a_crossing_ends_at_its_own_tip():
    image, mask, line = _stub_past_a_crossing(plug=False)
    con = _bare_end(image, mask, line)
    assert not con.found
    # on the stub's axis and at its tip (before: 13 px off, 10 px up the other strand)
    assert abs(con.end_uv[1] - 239.5) <= 1.5
    assert abs(con.end_uv[0] - 384.5) <= 1.5


def test_a_plug_beyond_a_stub_past_a_crossing_is_found():
    image, mask, line = _stub_past_a_crossing(plug=True)
    con = _bare_end(image, mask, line)
    assert con.found  # (before: no plug, the tip 13 px off up the other strand)
    assert np.hypot(*(con.end_uv - (359.5, 239.5))) <= 2.0
    assert np.hypot(*(con.connector_uv - (372.0, 239.5))) <= 2.0


def test_the_bench_plugs_past_crossings(bench_cable_scene, end_near):
    # bench draws, normal light (condition 0): seed 9 image 61, both ends, and seed 8
    # image 39, end A: a grey or black plug the mask missed, a width past a crossing of
    # the cable's own loop; the ends came out 19-31 px off, up the other strand
    for seed, index, sides in ((9, 61, (0, 1)), (8, 39, (0,))):
        scene = bench_cable_scene(seed, 0, index, "normal")
        result = estimate_grasps(scene.image)
        for k in sides:
            end = end_near(result, scene.ends_uv[k])
            assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
            assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
