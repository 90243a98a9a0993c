"""A bare tip butting against another strand of its own cable (a T): the tip and the
strand read as one wide run of the cable's own colour, which is no connector."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import ConnectorEstimate
from sensorimotor.cable.pipeline import _on_the_trace


def _u_line() -> np.ndarray:
    # from the tip at (100, 100) up to v = 0, over, and back down at u = 140
    up = np.column_stack([np.full(101, 100.0), np.linspace(100.0, 0.0, 101)])
    over = np.column_stack([np.linspace(101.0, 139.0, 39), np.zeros(39)])
    down = np.column_stack([np.full(101, 140.0), np.linspace(0.0, 100.0, 101)])
    return np.vstack([up, over, down])


def test_a_connector_on_another_stretch_of_the_trace_is_on_the_trace():
    line = _u_line()
    on = ConnectorEstimate(np.array([100.0, 100.0]), np.array([135.0, 95.0]), 10.0, "width")
    off = ConnectorEstimate(np.array([100.0, 100.0]), np.array([100.0, 95.0]), 10.0, "width")
    assert _on_the_trace(line, on, 8.0)  # 5 px from the far strand
    assert not _on_the_trace(line, off, 8.0)  # on the end's own stretch only


def test_the_bench_tip_against_its_own_strand_is_bare(bench_cable_scene, end_near):
    # bench draw: gradient (condition 3), seed 0, image 47, end B: a bare tip at the
    # picture's bottom edge against another strand, taken for a connector by width
    scene = bench_cable_scene(0, 3, 47, "gradient")
    result = estimate_grasps(scene.image)
    end = end_near(result, scene.ends_uv[0])
    assert np.hypot(*(end.end_uv - scene.ends_uv[0])) < 5.0
    assert np.isnan(end.connector_uv).all()
