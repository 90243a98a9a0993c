"""Segmentation, start point and sliding-window trace on hand-made cables (stages 1-4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.cable import (
    NoCable,
    SegmentOptions,
    TraceOptions,
    arc_length,
    cross_sections,
    find_start,
    otsu_bimodality,
    segment_cable,
    trace_cable,
)
from sensorimotor.sim.cables import render_cable

T = np.linspace(0.0, 1.0, 400)
BAR = np.stack([100 + 400 * T, 240 + 0 * T], axis=1)
ARC_CENTRE = np.array([320.0, 300.0])
ARC = ARC_CENTRE + 150.0 * np.stack([np.cos(np.radians(200 + 140 * T)),
                                     np.sin(np.radians(200 + 140 * T))], axis=1)
S_CURVE = np.stack([100 + 440 * T, 240 + 80 * np.sin(2 * np.pi * T)], axis=1)
_L = np.linspace(-3.2, 2 * np.pi + 3.2, 900)
LOOP = np.stack([150 + 40 * _L - 100 * np.sin(_L), 250 - 100 * np.cos(_L)], axis=1)


def _trace(image):
    seg = segment_cable(image)
    assert seg, str(seg)
    start = find_start(seg.mask, seg.contour, seg.width_px)
    assert start is not None
    return seg, trace_cable(seg.mask, start[0], start[1], seg.width_px, length_px=seg.length_px)


def _ends_match(trace, truth_a, truth_b, tol):
    got = trace.centerline[[0, -1]]
    err = min(np.hypot(*(got - [truth_a, truth_b]).T).max(),
              np.hypot(*(got - [truth_b, truth_a]).T).max())
    assert err <= tol, f"ends {got} vs {truth_a}, {truth_b}"


def test_otsu_bimodality_of_two_levels_is_one():
    values = np.array([10] * 900 + [200] * 100, dtype=np.uint8)
    threshold, eta, gap = otsu_bimodality(values)
    assert 10 <= threshold < 200
    assert eta > 0.99
    assert abs(gap - 190) < 1e-6
    flat = np.full(1000, 77, np.uint8)
    assert otsu_bimodality(flat)[1] == 0.0


def test_straight_bar_segmentation_width_and_length():
    image, truth = render_cable(BAR, 8)
    seg = segment_cable(image)
    assert seg
    assert seg.n_cables == 1
    assert 7.0 <= seg.width_px <= 12.0
    assert abs(seg.length_px - 400) < 25
    # the mask covers the truth and little more
    assert (seg.mask & truth).sum() >= 0.98 * truth.sum()
    assert seg.mask.sum() <= 1.4 * truth.sum()


@pytest.mark.parametrize("cable, table", [((230, 230, 230), (40, 40, 40)),
                                          ((30, 30, 30), (200, 200, 200)),
                                          ((40, 40, 200), (120, 120, 120))])
def test_segmentation_works_for_either_polarity_and_colour(cable, table):
    image, truth = render_cable(S_CURVE, 7, cable_colour=cable, table_colour=table)
    seg = segment_cable(image)
    assert seg
    assert (seg.mask & truth).sum() >= 0.97 * truth.sum()


def test_low_and_high_light_and_a_gradient_are_segmented():
    image, truth = render_cable(S_CURVE, 7, cable_colour=(60, 60, 220),
                                table_colour=(150, 150, 150))
    _h, w = truth.shape
    ramp = np.linspace(0.35, 1.4, w)[None, :, None]
    rng = np.random.default_rng(0)
    for gain in (0.25, 1.8, ramp):
        lit = np.clip(image * gain + rng.normal(0, 2, image.shape), 0, 255).astype(np.uint8)
        seg = segment_cable(lit)
        assert seg, str(seg)
        assert (seg.mask & truth).sum() >= 0.9 * truth.sum()


def test_two_cables_give_the_longer_and_say_there_were_two():
    image, _ = render_cable(BAR, 8)
    other, _ = render_cable(np.array([[100.0, 80.0], [350.0, 80.0]]), 8)
    both = np.minimum(image, other)
    seg = segment_cable(both)
    assert seg
    assert seg.n_cables == 2
    assert seg.length_px > 350  # the 400 px bar, not the 250 px one


def test_blobs_that_are_not_elongated_are_no_cable():
    image = np.full((240, 320, 3), 150, np.uint8)
    image[100:160, 100:170] = 20  # a box
    result = segment_cable(image)
    assert not result
    assert isinstance(result, NoCable)
    assert "elongated" in result.reason


def test_trace_of_a_straight_bar_reaches_both_ends():
    image, _ = render_cable(BAR, 8)
    _, trace = _trace(image)
    _ends_match(trace, BAR[0], BAR[-1], 3.0)
    assert np.abs(trace.centerline[:, 1] - 240).max() < 1.0
    assert not trace.truncated.any()
    assert len(trace.window_centers) >= 10


def test_trace_of_a_circle_arc_stays_on_the_radius():
    image, _ = render_cable(ARC, 8)
    _, trace = _trace(image)
    _ends_match(trace, ARC[0], ARC[-1], 5.0)
    radius = np.hypot(*(trace.centerline[2:-2] - ARC_CENTRE).T)  # the ends: see pipeline
    assert np.abs(radius - 150.0).max() < 1.5
    assert abs(arc_length(trace.centerline)[-1] - 150 * math.radians(140)) < 10


def test_trace_of_an_s_curve_reaches_both_ends():
    image, _ = render_cable(S_CURVE, 7)
    _, trace = _trace(image)
    _ends_match(trace, S_CURVE[0], S_CURVE[-1], 4.0)


def test_trace_passes_straight_through_self_crossings():
    image, _ = render_cable(LOOP, 8)
    _, trace = _trace(image)
    _ends_match(trace, LOOP[0], LOOP[-1], 5.0)
    # it went round the loops: as long as the cable
    assert arc_length(trace.centerline)[-1] > 0.9 * arc_length(LOOP)[-1]
    assert trace.wide.any()  # and it saw the crossings


def test_cable_cut_by_the_border_is_flagged_truncated():
    bar = np.stack([-50 + 400 * T, 240 + 0 * T], axis=1)
    image, _ = render_cable(bar, 8)
    _, trace = _trace(image)
    left = int(np.argmin(trace.centerline[[0, -1], 0]))
    assert trace.truncated[left]
    assert not trace.truncated[1 - left]
    assert trace.centerline[[0, -1]][left][0] < 1.0


def test_cross_sections_of_a_bar():
    mask = np.zeros((50, 80), bool)
    mask[20:29, :] = True  # 9 px wide, centre row 24
    pts = np.array([[40.0, 22.0], [10.0, 24.0], [60.0, 40.0]])
    tangents = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    offset, width = cross_sections(mask, pts, tangents, 8)
    np.testing.assert_allclose(width[:2], [9, 9])
    np.testing.assert_allclose(offset[:2], [2.0, 0.0])  # normal (-t_v, t_u) = +v
    assert np.isnan(offset[2]) and width[2] == 0  # nothing within 8 px


def test_options_check_their_fields():
    with pytest.raises(ValueError, match="max_turn_deg"):
        TraceOptions(max_turn_deg=120)
    with pytest.raises(ValueError, match="methods"):
        SegmentOptions(methods=("magic",))
    with pytest.raises(ValueError, match="width_px"):
        trace_cable(np.ones((10, 10), bool), np.zeros(2), np.array([1.0, 0.0]), 0.0)
