"""An end whose tip lies on another stretch of its own trace: the end butts against a
strand of its own cable, and the trace ran on along that strand (or took the wrong
branch where the two meet). The end is read where its own branch leaves the strand."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sensorimotor.cable.pipeline as pipeline
from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.pipeline import _off_own_stretch, _off_strand, _without_stretch

WIDTH = 8.0


def _path(*corners: tuple[float, float]) -> np.ndarray:
    """A polyline through ``corners``, a vertex every pixel."""
    pts = [np.array(corners[0], dtype=float)]
    for a, b in pairwise(corners):
        a, b = np.array(a, dtype=float), np.array(b, dtype=float)
        n = max(1, round(float(np.hypot(*(b - a)))))
        pts += [a + (b - a) * t for t in np.arange(1, n + 1) / n]
    return np.array(pts)


def _flags(line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.full(len(line), WIDTH), np.zeros(len(line), dtype=bool)


def _t_line() -> np.ndarray:
    # the tip at (100, 50) on a strand at u = 100, the end's own branch leaving it
    # leftwards at v = 40; around, and down that strand from above, straight through
    return _path((100, 50), (100, 44), (94, 40), (20, 40), (20, -30), (100, -30),
                 (100, 200))


def _y_line() -> np.ndarray:
    # the tip at the junction (100, 100); the trace went up the strand from there,
    # around, and came back down a diagonal branch into the junction and on down: the
    # strand runs straight through (up and down), the diagonal branch is the end
    return _path((100, 100), (100, -40), (40, -40), (40, 40), (100, 100), (100, 250))


def test_a_plain_end_and_a_hairpin_are_on_no_other_stretch():
    straight = _path((0, 0), (200, 0))
    hairpin = _path((0, 0), (100, 0), (100, 20), (0, 20))  # strands 2.5 widths apart
    assert _off_own_stretch(straight, WIDTH) is None
    assert _off_own_stretch(hairpin, WIDTH) is None
    assert _off_strand(straight, *_flags(straight), WIDTH) is None


def test_the_tip_leaves_the_stretch_half_a_width_from_it():
    k, tip = _off_own_stretch(_t_line(), WIDTH)
    assert 0 < k < 20
    # on the segment (100, 44) -> (94, 40), where it first lies 4 px from u = 100
    assert 95.5 <= tip[0] <= 96.0
    assert abs(tip[1] - (44.0 - (100.0 - tip[0]) * 4.0 / 6.0)) < 1e-9


def test_a_stretch_straight_through_cuts_the_run_along_it():
    line = _t_line()
    got = _off_strand(line, *_flags(line), WIDTH)
    assert got is not None
    new, widths, wide = got
    assert len(new) == len(widths) == len(wide)
    assert 95.5 <= new[0, 0] <= 96.0 and new[0, 1] < 42.0
    assert np.allclose(new[1:], line[len(line) - len(new) + 1:])  # the rest as it was


def test_an_end_straight_into_the_outgoing_branch_reroutes_the_trace():
    line = _y_line()
    new, widths, wide = _off_strand(line, *_flags(line), WIDTH)
    # the end is the diagonal branch's tip, half a width off the strand
    assert np.hypot(*(new[0] - [96.0, 96.0])) < 0.8
    # then back along the diagonal, around, down the strand, and on to the far end
    assert new[5, 0] < new[0, 0] and new[5, 1] < new[0, 1]
    assert np.allclose(new[-1], line[-1])
    down = new[(new[:, 0] == 100.0) & (new[:, 1] > 0)]
    assert np.all(np.diff(down[:, 1]) > 0)  # down the strand once, in order
    assert len(new) == len(widths) == len(wide)


def test_an_end_straight_into_the_incoming_branch_is_left_as_it_is():
    # the trace came up from below into the junction and turned off to the right; the
    # tip's branch goes straight on up: the tip lies where the trace put it
    line = _path((100, 100), (100, -40), (200, -40), (200, 300), (100, 300), (100, 100),
                 (180, 180))
    assert _off_strand(line, *_flags(line), WIDTH) is None


def test_the_strand_is_taken_out_near_the_tip_only():
    line = _path((96, 42), (20, 40), (20, -30), (100, -30), (100, 200))
    mask = np.zeros((220, 140), dtype=bool)
    for a, b in pairwise(line):
        for t in np.linspace(0, 1, 5):
            u, v = np.round(a + t * (b - a)).astype(int)
            if v >= 0:
                mask[max(v - 4, 0):v + 5, max(u - 4, 0):u + 5] = True
    before = mask.copy()
    out = _without_stretch(mask, line, WIDTH)
    assert np.array_equal(mask, before)  # the caller's mask is not touched
    assert not out[42, 100] and not out[60, 100]  # the strand beside the tip
    assert out[150, 100] and out[40, 60]  # the strand far off, and the end's own branch


def test_the_bench_plug_against_its_own_strand(bench_cable_scene, end_near, monkeypatch):
    # bench draw: normal light (condition 0), seed 0, image 5, end A: a plug whose face
    # lies against a strand of its own cable at a slant; the trace went from the plug's
    # branch on down that strand, and the end came out on the strand's far side
    scene = bench_cable_scene(0, 0, 5, "normal")
    truth = scene.ends_uv[0]
    end = end_near(estimate_grasps(scene.image), truth)
    assert np.hypot(*(end.end_uv - truth)) < 5.0
    assert np.hypot(*(end.connector_uv - scene.connector_uv[0])) < 5.0
    monkeypatch.setattr(pipeline, "_off_strand", lambda *args: None)
    end = end_near(estimate_grasps(scene.image), truth)
    assert np.hypot(*(end.end_uv - truth)) > 5.0


@pytest.mark.parametrize("bad", [np.zeros((1, 2)), np.zeros((0, 2))])
def test_too_short_a_line_is_on_no_stretch(bad):
    assert _off_own_stretch(bad, WIDTH) is None


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 80),
       repeat=st.booleans(), scale=st.sampled_from([3.0, 10.0, 40.0]))
def test_random_lines_give_a_consistent_line_or_none(seed, n, repeat, scale):
    # random walks that come back on themselves (some with repeated vertices: steps of
    # zero length); whatever the case, a line that starts on it, or None
    rng = np.random.default_rng(seed)
    line = np.cumsum(rng.normal(0.0, scale, (n, 2)), axis=0) + 200.0
    if repeat:
        line = np.repeat(line, 2, axis=0)
    widths, wide = np.full(len(line), WIDTH), rng.random(len(line)) < 0.2
    got = _off_strand(line, widths, wide, WIDTH)
    if got is None:
        return
    new, new_widths, new_wide = got
    assert new.ndim == 2 and new.shape[1] == 2 and len(new) >= 2
    assert len(new) == len(new_widths) == len(new_wide)
    assert np.isfinite(new).all() and new_wide.dtype == bool
    # every vertex after the new tip is one of the line's own
    assert all(np.any(np.all(line == p, axis=1)) for p in new[1:])
