"""Where a plug ends: one the mask missed, found beyond a bare tip, is centred across
between the points where its contrast falls to half its plateau, not on the low
threshold's runs, which also take in the table's clouding beside it; and a plug's far
face lies where the colour leaves the plug's, also onto a table of another shade."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import GraspOptions, _plug_beyond


def test_clouding_beside_a_plug_does_not_pull_its_end_aside():
    # a dark plug (v 232..247, its midline at 239.5) beyond a bare tip at u = 420.5, and
    # beside it on one side a patch of the table 18 levels lighter (the low threshold's
    # level is 11): the low runs reach across both, their middle 4 px aside
    image = np.full((480, 640, 3), (120, 130, 140), np.uint8)
    cv2.rectangle(image, (421, 232), (444, 247), (25, 25, 25), thickness=cv2.FILLED)
    cv2.rectangle(image, (421, 222), (444, 231), (138, 148, 158), thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    plug = _plug_beyond(image, np.array([420.5, 239.5]), np.array([1.0, 0.0]), 8.0,
                        GraspOptions(), np.array([235.0, 235.0, 235.0]))
    assert plug is not None
    assert abs(plug.end_uv[1] - 239.5) <= 1.0
    assert abs(plug.connector_uv[1] - 239.5) <= 1.0
    assert abs(plug.end_uv[0] - 444.5) <= 1.0  # its far face, as before


def test_the_bench_plug_on_a_clouded_table(bench_cable_scene, end_near):
    # bench draw: normal light (condition 0), seed 14, image 13, end B: a dark plug the
    # mask missed, on a clouded table with another strand in the look-ahead's patch; its
    # end came out 6.6 px aside, at a corner of the far face
    scene = bench_cable_scene(14, 0, 13, "normal")
    truth = scene.ends_uv[1]
    end = end_near(estimate_grasps(scene.image), truth)
    assert np.hypot(*(end.end_uv - truth)) < 5.0  # (the bench's tolerance; 6.6 px before)
    assert np.hypot(*(end.connector_uv - scene.connector_uv[1])) < 5.0


def test_a_far_face_onto_a_table_of_another_shade_is_found():
    from sensorimotor.cable.grasp import _plug_face

    # the plug ends at u = 430; beyond it the table lies in a shadow's gradient, another
    # colour than the table beside the plug's end (168, 88, 17): nearer the plug's colour
    # than that, but far from the plug's own
    image = np.full((40, 480, 3), (208, 158, 131), np.uint8)
    image[:, :430] = (203, 124, 54)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    plug = np.tile([203.0, 124.0, 54.0], (10, 1))
    end = _plug_face(image, np.array([424.0, 20.0]), np.array([1.0, 0.0]), plug,
                     np.array([168.5, 88.5, 17.0]), 8.0, 31.5)
    assert abs(end[0] - 429.5) <= 1.0 and end[1] == 20.0
    # on the blend of plug and table, where the table is the one given, as before
    image[:, 430:] = (168, 88, 17)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    end = _plug_face(image, np.array([424.0, 20.0]), np.array([1.0, 0.0]), plug,
                     np.array([168.5, 88.5, 17.0]), 8.0, 31.5)
    assert abs(end[0] - 429.5) <= 1.0
