"""Hand-made cases for failures seen on simulated scenes (fifth set): the grasp tangent
where another strand lies against the cable, a plug beyond a bare tip that is a shade of
the table, a bare end lying against another strand, the cable's colour near an end read
off plain cable, and a plug whose mask runs on to the border."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import GraspOptions, estimate_grasps, find_connector, grasp_tangent


@pytest.mark.parametrize("factor", [0.0, GraspOptions().single_width_factor])
def test_grasp_tangent_follows_its_own_strand_where_another_lies_against_it(factor):
    # a straight cable (9 px, along v = 240, tip at u = 100); another strand overlaps its
    # lower edge by 6 px from u = 142 to 163, just past the grasp point (u = 140): the
    # runs there read 12 px (under the 1.3 widths a crossing reads) with their middles
    # 1.5 px low, and pulled the tangent round (5.8 degrees with a cubic spline, 3.1
    # with the quadratic one)
    yy, xx = np.mgrid[0:480, 0:640]
    mask = (np.abs(yy - 240) <= 4) & (xx >= 100)
    mask |= (np.abs(yy - 243) <= 4) & (xx >= 142) & (xx <= 163)
    line = np.stack([np.linspace(100.0, 400.0, 301), np.full(301, 240.0)], axis=1)
    got = grasp_tangent(mask, line, 40.0, 9.0, GraspOptions(single_width_factor=factor))
    assert got is not None
    grasp_uv, tangent, _ = got
    err = np.degrees(np.arccos(min(1.0, abs(float(tangent.direction[0])))))
    if factor:
        assert err <= 1.0
        assert abs(grasp_uv[1] - 240.0) <= 0.5
    else:
        assert err > 2.5  # the case the width check is for


def test_single_width_factor_must_be_non_negative():
    with pytest.raises(ValueError, match="single_width_factor"):
        GraspOptions(single_width_factor=-1.0)


def test_no_plug_beyond_a_bare_tip_where_a_shade_of_the_table_runs_on_past_the_look_ahead():
    # a bare cable (9 px) ends at u = 300 on a grey table; beyond it a darker stripe of
    # the table runs along the axis: 13 px across for 24 px, then 5 px across to the
    # border. The runs across stop looking plug-like after 24 px, but the contrast on
    # the axis never falls: no far face, no plug (a 24 px plug before)
    image = np.full((480, 640, 3), 200, np.uint8)
    image[236:245, 100:301] = (120, 200, 240)
    image[234:247, 301:325] = 180
    image[238:243, 325:] = 180
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:301] = True
    from_end = np.stack([np.linspace(300.0, 100.0, 201), np.full(201, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, np.array([120.0, 200.0, 240.0]),
                         GraspOptions(), None, np.array([200.0, 200.0, 200.0]))
    assert not got.found
    assert abs(got.end_uv[0] - 300.5) <= 1.0


def _hook_against_strand(gap_px: float) -> np.ndarray:
    """A light cable (9 px) on a darker table: a straight stretch along v = 240, a half
    turn, back along v = 400 and up again at u = 340 to end ``gap_px`` short of the
    first stretch's lower edge (v = 244.5): its tip at v = 245 + gap_px."""
    image = np.full((480, 640, 3), (90, 110, 130), np.uint8)
    a = np.linspace(-np.pi / 2, np.pi / 2, 60)
    b = np.linspace(np.pi / 2, np.pi, 40)
    path = np.vstack([np.stack([np.linspace(100, 480, 100), np.full(100, 240.0)], 1),
                      np.stack([480 + 80 * np.cos(a), 320 + 80 * np.sin(a)], 1),
                      np.stack([np.linspace(480, 400, 20), np.full(20, 400.0)], 1),
                      np.stack([400 + 60 * np.cos(b), 340 + 60 * np.sin(b)], 1),
                      np.stack([np.full(30, 340.0), np.linspace(340, 245 + gap_px, 30)], 1)])
    cv2.polylines(image, [np.round(path * 16).astype(np.int32)], False, (235, 235, 235), 9,
                  cv2.LINE_AA, shift=4)
    return cv2.GaussianBlur(image, (0, 0), 1.0)


def test_a_bare_end_lying_against_another_strand_ends_where_it_meets_it():
    # the mask joins the tip to the strand across its end; the trace runs on through
    # the strand (a crossing) and finds nothing beyond: its end lay on the strand's far
    # side (v 234, 14 px off); the tip is where the runs widen into the strand
    result = estimate_grasps(_hook_against_strand(3.0))
    assert result
    tips = np.array([e.end_uv for e in result.ends])
    k = int(np.argmin(np.abs(tips[:, 0] - 340.0)))
    assert np.hypot(*(tips[k] - (340.0, 248.0))) <= 2.5
    assert not result.ends[k].has_connector


def test_the_cable_colour_near_an_end_is_read_off_plain_cable():
    # a white cable (9 px) with a blue plug (15 px wide, u 100..117) whose mask is split
    # across at four columns; the inner half of the searched stretch (u 140..180) holds a
    # blue thing lying across the cable for 26 px (another end's plug, a crossing): read
    # as the cable's colour there, it hid the plug's, the split runs were not bridged and
    # no connector was found
    image = np.full((480, 640, 3), (190, 160, 125), np.uint8)
    image[236:245, 100:400] = (252, 252, 252)
    image[233:248, 100:118] = (200, 130, 60)
    image[230:251, 140:166] = (200, 130, 60)
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:400] = True
    mask[233:248, 100:118] = True
    for u in (104, 105, 110, 112):
        mask[233:236, u] = mask[245:248, u] = False
    mask[230:251, 140:166] = True
    from_end = np.stack([np.linspace(100.0, 399.0, 300), np.full(300, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, np.array([252.0, 252.0, 252.0]),
                         GraspOptions(), None, np.array([190.0, 160.0, 125.0]))
    assert got.found
    assert abs(got.end_uv[0] - 99.5) <= 1.0
    assert abs(got.connector_uv[0] - 108.5) <= 1.0


def test_a_plug_whose_mask_runs_on_to_the_border_in_a_strip_is_no_cut_end(monkeypatch):
    # a red cable (9 px) on a dark table ends in a white plug whose far face lies 19 px
    # from the right border; a strip of mask 5 px wide runs on from the face to the border
    # (as segmentation can leave): the trace follows it there and called the end cut,
    # which dropped the plug the connector search had found at its face
    from dataclasses import replace

    from sensorimotor.cable import pipeline
    from sensorimotor.cable.segment import segment_cable

    image = np.full((480, 640, 3), (60, 57, 70), np.uint8)
    image[236:245, 200:600] = (60, 60, 220)
    image[233:248, 600:620] = (250, 250, 250)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)

    def with_strip(bgr, options=None):
        seg = segment_cable(bgr, options)
        mask = seg.mask.copy()
        mask[238:243, 620:640] = True
        return replace(seg, mask=mask)

    monkeypatch.setattr(pipeline, "segment_cable", with_strip)
    result = estimate_grasps(image)
    assert result
    end = min(result.ends, key=lambda e: abs(e.end_uv[0] - 619.5))
    assert abs(end.end_uv[0] - 619.5) <= 1.0
    assert not end.truncated
    assert end.has_connector
    assert abs(end.connector_uv[0] - 609.5) <= 1.5
