"""The grasp distance runs from the connector's centre, half the connector's length
before its inner edge (the centre's mirror image of the face, projected onto the
centerline). A trace that hooked round inside a wide plug made the centerline there
longer than the plug, and the grasp point, put the grasp distance on from half the
plug's length along the line, fell short by as much."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import angle_difference_deg, estimate_grasps
from sensorimotor.cable.grasp import ConnectorEstimate, GraspOptions
from sensorimotor.cable.pipeline import _inner_edge_at
from sensorimotor.cable.trace import arc_length
from sensorimotor.sim.cables import true_grasps


def _hooked():
    # a plug from its face at u = 430 to its inner edge at u = 400 (centre 415), the
    # trace hooking 8 px aside inside it; the cable goes on to the left
    hook = np.array([[430.0, 240.0], [428.0, 248.0], [420.0, 249.0], [410.0, 244.0],
                     [402.0, 240.0]])
    cable = np.column_stack([np.arange(396.0, 100.0, -4.0), np.full(74, 240.0)])
    return np.vstack([hook, cable])


def test_the_connector_ends_at_its_inner_edge_along_a_hooked_line():
    line = _hooked()
    con = ConnectorEstimate(np.array([430.0, 240.0]), np.array([415.0, 240.0]), 30.0,
                            "width")
    s_inner = _inner_edge_at(line, con, 48.0)
    # the inner edge (400, 240) lies 2 px past the hook's last vertex (402, 240)
    assert s_inner == pytest.approx(float(arc_length(line[:5])[-1]) + 2.0)
    assert s_inner > 36.0  # (the connector is 30 px long: its centre at 15 px, before)


def test_a_straight_line_through_the_connector_gives_its_length():
    line = np.column_stack([np.arange(430.0, 100.0, -2.0), np.full(165, 240.0)])
    con = ConnectorEstimate(np.array([430.0, 240.0]), np.array([415.0, 240.0]), 30.0,
                            "width")
    assert _inner_edge_at(line, con, 48.0) == pytest.approx(30.0)
    # an inner edge off the line's end (a short line) gives the connector's length
    assert _inner_edge_at(line[:3], con, 48.0) == pytest.approx(30.0)


def test_the_bench_plug_with_a_hooked_trace(bench_cable_scene, end_near):
    # bench draw: normal light (condition 0), seed 2, image 59, the end at (465, 295):
    # the trace hooked 7 px aside inside the plug, the grasp point lay 8 px short of the
    # true one and its direction 5.6 degrees off
    scene = bench_cable_scene(2, 0, 59, "normal")
    truth = true_grasps(scene, GraspOptions().grasp_distance_px)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (465.0, 295.0)).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.grasp_uv - truth.grasp_uv[k])) < 2.5
    assert angle_difference_deg(end.cable_angle_deg, truth.angle_deg[k]) < 5.0
