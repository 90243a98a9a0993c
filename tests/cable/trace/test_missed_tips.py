"""A trace that ends where the cable does not leaves the stretch out to the true tip
beyond that end; the pipeline then traces from that tip, or joins the first trace to
the one from the tip, and keeps the one that misses fewer ends."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import CableOptions, estimate_grasps
from sensorimotor.cable.pipeline import _doubled, _farthest_from, _missed_tips, _spliced
from sensorimotor.cable.trace import Trace
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene


def _mask_of(lines: list[np.ndarray], width: int, shape=(200, 300)) -> np.ndarray:
    canvas = np.zeros(shape, np.uint8)
    cv2.polylines(canvas, [np.rint(p).astype(np.int32) for p in lines], False, 1,
                  thickness=width)
    return canvas.astype(bool)


def _bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    return cv2.boundingRect(mask.view(np.uint8))


def _trace(points, cut=(False, False)) -> Trace:
    line = np.asarray(points, dtype=np.float64)
    n = len(line)
    return Trace(centerline=line, widths=np.full(n, 9.0), wide=np.zeros(n, bool),
                 window_centers=line[:-1], window_directions=np.tile([1.0, 0.0], (n - 1, 1)),
                 window_size=(9.0, 29.0), start_uv=line[0], truncated=np.array(cut))


def test_the_farthest_pixel_counts_steps_within_the_mask():
    # a U: straight across, the far arm's tip is nearer but not through the mask
    left = np.zeros((40, 40), np.uint8)
    left[5:8, 5:35] = 1
    left[5:35, 32:35] = 1
    left[32:35, 5:35] = 1
    u, v, steps = _farthest_from(left, 5.0, 6.0, 1.5)
    assert u == 5 and 32 <= v <= 34  # the far arm's tip
    assert steps >= 2 * 27  # along both arms, not the 27 px straight down
    assert _farthest_from(left, 20.0, 20.0, 3.0) == (-1, -1, -1)  # nothing that near


def test_a_trace_stopped_short_of_the_tip_misses_it():
    line = np.array([[20.0, 100.0], [280.0, 100.0]])
    mask = _mask_of([line], 9)
    short = np.array([[20.0, 100.0], [180.0, 100.0]])
    a, b = _missed_tips(mask, short, 9.0, _bbox(mask))
    assert a is None
    assert b is not None and b[0] >= 280.0 and abs(b[1] - 100.0) <= 4.0
    assert _missed_tips(mask, line, 9.0, _bbox(mask)) == [None, None]


def test_a_plug_beyond_the_end_is_no_missed_stretch():
    line = np.array([[20.0, 100.0], [250.0, 100.0]])
    mask = _mask_of([line], 9)
    mask[88:113, 250:275] = True  # a plug 25 px wide, 25 long past the trace's end
    assert _missed_tips(mask, line, 9.0, _bbox(mask)) == [None, None]


def test_a_first_trace_ending_on_the_second_is_joined_to_it():
    first = _trace([[20.0, 100.0], [100.0, 100.0], [150.0, 100.0]], cut=(True, False))
    second = _trace([[200.0, 60.0], [150.0, 101.0], [200.0, 101.0], [280.0, 101.0]])
    joined = _spliced(first, second, 9.0)
    assert joined is not None
    assert tuple(joined.centerline[0]) == (20.0, 100.0)
    assert tuple(joined.centerline[-1]) == (280.0, 101.0)
    assert len(joined.centerline) == len(joined.widths) == len(joined.wide) == 5
    assert joined.truncated.tolist() == [True, False]
    # an end that lies off the other trace: no join
    apart = _trace([[150.0, 140.0], [280.0, 140.0]])
    assert _spliced(first, apart, 9.0) is None


def test_a_trace_out_along_a_strand_and_back_is_doubled():
    out = np.array([[20.0, 100.0], [200.0, 100.0]])
    assert _doubled(out, 9.0) == 0.0
    back = np.vstack([out, [[200.0, 101.0], [20.0, 101.0]]])
    assert _doubled(back, 9.0) > 0.9
    # a loop crossing itself once: only the points at the crossing
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    loop = np.column_stack([150.0 + 60.0 * np.sin(2.0 * t), 100.0 + 60.0 * np.sin(t)])
    assert 0.0 < _doubled(loop, 9.0) < 0.1


@pytest.mark.parametrize(("lighting", "condition", "seed", "index"),
                         [("high", 2, 2, 34), ("low", 1, 1, 33), ("gradient", 3, 4, 6),
                          ("high", 2, 14, 6)])
def test_a_trace_that_ended_short_of_a_tip_is_mended(lighting, condition, seed, index):
    # bench scenes: the trace cut a bend short and stopped 50 px from the plug (high
    # light), or took a wrong branch in a knot (low light, gradient); in the last, a mask
    # twice the width measured, a trace out and back along it must not win
    rng = np.random.default_rng([seed, condition])
    opts = CableSceneOptions(lighting=lighting)
    for _ in range(index):
        simulate_cable_scene(rng, opts)
    scene = simulate_cable_scene(rng, opts)
    result = estimate_grasps(scene.image, CableOptions())
    assert result
    found = np.array([e.end_uv for e in result.ends])
    err = np.hypot(*(found[:, None, :] - scene.ends_uv[None, :, :]).transpose(2, 0, 1))
    assert min(err[0, 0] + err[1, 1], err[0, 1] + err[1, 0]) <= 10.0
