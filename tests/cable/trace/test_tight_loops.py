"""Hand-made cases for trace failures seen on simulated scenes: tight loops (the
simulator's loops, whose tightest bend has a radius of only one and a half to three cable
widths) where a start inside the loop, or windows a cable width long, lost the cable."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import (
    TraceOptions,
    arc_length,
    estimate_grasps,
    find_start,
    segment_cable,
    trace_cable,
)
from sensorimotor.sim.cables import render_cable


def _loop_curve(radius: float, theta0: float, sgn: float,
                n: int = 420) -> tuple[np.ndarray, tuple[int, int]]:
    """A cable with one loop drawn like the simulator's: the curvature rises and falls as
    sin^2 over ``2 pi radius`` pixels of arc and integrates to 2 pi, so its tightest
    bend has half that radius. Returns the centerline (1 px apart) and the index range
    of the loop."""
    loop = 2.0 * np.pi * radius
    kappa = np.zeros(n)
    start = int((n - loop) / 2)
    ramp = np.sin(np.linspace(0.0, np.pi, int(loop))) ** 2
    kappa[start:start + len(ramp)] += sgn * ramp * (2.0 * np.pi / ramp.sum())
    theta = theta0 + np.concatenate([[0.0], np.cumsum(kappa[:-1])])
    pts = np.stack([np.cumsum(np.cos(theta)), np.cumsum(np.sin(theta))], axis=1)
    return pts - pts.mean(axis=0) + [320.0, 240.0], (start, start + len(ramp))


def _end_error(ends: np.ndarray, line: np.ndarray) -> float:
    truth = line[[0, -1]]
    return float(min(np.hypot(*(ends - truth).T).max(),
                     np.hypot(*(ends - truth[::-1]).T).max()))


@pytest.mark.parametrize(("radius", "theta0", "width"), [(30.0, 2.1, 10.0), (33.0, 1.4, 9.0)])
def test_start_is_taken_on_a_straight_stretch_not_in_a_tight_loop(radius, theta0, width):
    # the first candidate of plain width lies on the loop; a trace from there must find
    # its way out through the loop's crossing from inside, and here it did not
    line, (lo, hi) = _loop_curve(radius, theta0, -1.0)
    image, _ = render_cable(line, width)
    seg = segment_cable(image)
    start = find_start(seg.mask, seg.contour, seg.width_px)
    assert start is not None
    index = int(np.argmin(np.hypot(*(line - start[0]).T)))
    assert not lo <= index <= hi, f"the start lies on the loop (index {index} in {lo}..{hi})"
    result = estimate_grasps(image)
    assert result, str(result)
    assert _end_error(np.array([e.end_uv for e in result.ends]), line) <= 3.0


@pytest.mark.parametrize("theta0", [0.7, 1.4])
def test_trace_through_a_tight_loop_retries_with_half_steps_where_it_left_the_cable(theta0):
    # a 10 px cable whose loop bends down to 15 px radius, traced from the middle of the
    # loop: full steps drift off the cable's outer side in the tight bend (the bounded
    # turn lands beside the cable, slanted windows read it as a crossing) and the trace
    # ends far off; the retry with half steps there follows the loop out to both ends
    line, _ = _loop_curve(30.0, theta0, -1.0)
    _, mask = render_cable(line, 10.0)
    k = len(line) // 2
    d = line[k + 5] - line[k - 5]
    d = d / np.linalg.norm(d)
    length = float(arc_length(line)[-1])
    plain = trace_cable(mask, line[k], d, 10.0, TraceOptions(halve_off_mask=False), length)
    assert _end_error(plain.centerline[[0, -1]], line) > 20.0  # the failure, kept in view
    trace = trace_cable(mask, line[k], d, 10.0, TraceOptions(), length)
    assert _end_error(trace.centerline[[0, -1]], line) <= 3.0
