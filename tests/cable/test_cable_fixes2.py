"""Hand-made cases for failures seen on simulated scenes (second set): the trace must not
jump across table from a plug to cable lying beyond it, and a plug beyond the mask is
found on a table whose shade varies across the plug."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import TraceOptions, arc_length, estimate_grasps, trace_cable
from sensorimotor.sim.cables import render_cable


def _bar(mask: np.ndarray, u0: int, u1: int, v: int, half: int) -> None:
    mask[v - half:v + half + 1, u0:u1 + 1] = True


def test_trace_stops_at_a_plug_with_other_cable_beyond_a_strip_of_table():
    # a cable (7 px) ending in a plug (17 px wide, u 150..170) and, 12 px beyond it
    # across bare table, another stretch of cable on the same line: the other end of a
    # looped cable lying next to the plug
    mask = np.zeros((200, 320), dtype=bool)
    _bar(mask, 20, 150, 100, 3)
    _bar(mask, 150, 170, 100, 8)
    _bar(mask, 183, 290, 100, 3)
    trace = trace_cable(mask, np.array([80.0, 100.0]), np.array([1.0, 0.0]), 7.0,
                        TraceOptions())
    u = trace.centerline[:, 0]
    assert u.max() <= 172.0, f"the trace crossed the table gap to u = {u.max():.1f}"
    assert u.max() >= 165.0  # ... but ran through the plug to its far face
    assert u.min() <= 22.0


@pytest.mark.parametrize(("k", "r"), [(11.0, 25.0), (11.0, 28.0)])
def test_trace_still_runs_through_a_loop_whose_crossing_has_a_notch(k, r):
    # a tight loop (prolate cycloid) whose strands meet at an acute angle: a straight
    # path through the crossing cuts the notch of table between them, yet the mask
    # joins them there, and the trace must go on through it to both ends
    t = np.linspace(-np.pi - 2.0, np.pi + 2.0, 900)
    line = np.stack([320 + k * t - r * np.sin(t), 250 - r * np.cos(t)], axis=1)
    image, _ = render_cable(line, 7)
    result = estimate_grasps(image)
    assert result, str(result)
    got = np.array([e.end_uv for e in result.ends])
    truth = line[[0, -1]]
    err = min(np.hypot(*(got - truth).T).max(), np.hypot(*(got - truth[::-1]).T).max())
    assert err <= 3.0


def test_plug_beyond_the_mask_on_a_table_shaded_across_it():
    # a bright cable on a mid-grey table with a dark plug that the mask misses; the
    # table darkens steeply across the plug (a soft shadow's edge along the cable), so
    # one table colour for the whole patch would take the shaded side for plug too
    line = np.stack([np.linspace(120.0, 420.0, 300), np.full(300, 240.0)], axis=1)
    image, _ = render_cable(line, 8, cable_colour=(235, 235, 235),
                            table_colour=(140, 140, 140))
    ramp = np.clip((np.arange(480, dtype=np.float64) - 200.0) * 1.0, -40.0, 40.0)
    image = np.clip(image.astype(np.float64) - ramp[:, None, None], 0, 255).astype(np.uint8)
    cv2.rectangle(image, (424, 231), (445, 248), (40, 40, 40), thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 1.0)
    result = estimate_grasps(image)
    assert result, str(result)
    end = max(result.ends, key=lambda e: e.end_uv[0])
    assert end.has_connector
    assert abs(end.end_uv[0] - 445.5) <= 3.0
    assert np.hypot(*(end.connector_uv - [434.5, 239.5])) <= 3.0
    assert arc_length(result.centerline)[-1] >= 300.0
