"""Hand-made cases for failures seen on simulated scenes: tight loops and bent ends, a plug
the mask misses behind a blurred seam, a looped cable whose loop lies in a hard shadow."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from sensorimotor.cable import arc_length, estimate_grasps, segment_cable
from sensorimotor.sim.cables import render_cable


def _loop(k: float, r: float) -> np.ndarray:
    """A prolate cycloid with one loop: ``k / r`` sets how tight the loop is."""
    t = np.linspace(-np.pi - 2.0, np.pi + 2.0, 900)
    return np.stack([320 + k * t - r * np.sin(t), 250 - r * np.cos(t)], axis=1)


def _end_error(result, truth: np.ndarray) -> float:
    got = np.array([e.end_uv for e in result.ends])
    return float(min(np.hypot(*(got - truth).T).max(), np.hypot(*(got - truth[::-1]).T).max()))


@pytest.mark.parametrize(("k", "r", "width"), [(12, 40, 8), (9, 30, 7), (7.5, 25, 6),
                                               (8, 32, 8)])
def test_tight_loops_are_traced_through_to_both_bent_ends(k, r, width):
    line = _loop(k, r)
    image, _ = render_cable(line, width)
    result = estimate_grasps(image)
    assert result, str(result)
    # both ends, which bend right up to the tip, within 3 px
    assert _end_error(result, line[[0, -1]]) <= 3.0
    length = arc_length(result.centerline)[-1]
    assert abs(length - arc_length(line)[-1]) <= 0.1 * arc_length(line)[-1]


def test_bent_bare_end_tip_is_found_across_the_cable():
    t = np.radians(np.linspace(150.0, 390.0, 500))
    line = np.array([320.0, 240.0]) + 45.0 * np.stack([np.cos(t), np.sin(t)], axis=1)
    image, _ = render_cable(line, 8)
    result = estimate_grasps(image)
    assert result, str(result)
    assert _end_error(result, line[[0, -1]]) <= 2.0


def test_dark_plug_behind_a_seam_is_found_though_the_mask_misses_it():
    line = np.stack([np.linspace(120.0, 420.0, 300), np.full(300, 240.0)], axis=1)
    image, _ = render_cable(line, 8, cable_colour=(235, 235, 235),
                            table_colour=(120, 130, 140))
    # the bright cable's mask ends at u = 420.5; a dark plug 2.2 widths wide, u from
    # 425 to 444, lies beyond a seam of table colour (strain relief, blur)
    cv2.rectangle(image, (425, 231), (444, 248), (25, 25, 25), thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 1.0)
    result = estimate_grasps(image)
    assert result, str(result)
    end = max(result.ends, key=lambda e: e.end_uv[0])
    assert end.has_connector
    assert np.hypot(*(end.end_uv - [444.5, 239.5])) <= 1.0  # the far face, half contrast
    # the connector spans tip to face, seam included
    assert np.hypot(*(end.connector_uv - [432.5, 239.5])) <= 1.5


def test_looped_cable_with_its_loop_in_a_hard_shadow_is_no_object_outline():
    line = _loop(30, 60)
    image, truth = render_cable(line, 8, cable_colour=(60, 170, 60),
                                table_colour=(170, 180, 185))
    shadow = np.zeros(image.shape[:2], np.uint8)
    cv2.fillPoly(shadow, [np.array([[220, 120], [470, 120], [470, 300], [220, 300]])], 1)
    image[shadow > 0] = (image[shadow > 0] * 0.45).astype(np.uint8)
    seg = segment_cable(image)
    assert seg, str(seg)
    overlap = (seg.mask & truth).sum() / truth.sum()
    assert overlap > 0.9


def test_thin_white_cable_is_not_outvoted_by_a_dark_distractor():
    t = np.linspace(0.0, 1.0, 400)
    line = np.stack([100 + 420 * t, 120 + 60 * np.sin(2 * np.pi * t)], axis=1)
    image, truth = render_cable(line, 5, cable_colour=(245, 245, 245),
                                table_colour=(200, 205, 205))
    cv2.line(image, (380, 380), (560, 300), (30, 30, 30), 14)  # a thick dark bar
    seg = segment_cable(image)
    assert seg, str(seg)
    assert (seg.mask & truth).sum() > 0.7 * truth.sum()


@pytest.mark.parametrize("tilt_deg", [-8.0, 8.0])
def test_plug_beyond_the_mask_ends_on_its_own_midline_not_the_tilted_cable_axis(tilt_deg):
    from sensorimotor.cable.grasp import GraspOptions, _plug_beyond

    # a bare end's axis a few degrees off (bent cable, noise) used to tilt the plug's far
    # face sideways by span * sin(tilt); a lighter ridge along the plug's middle, close
    # to the table's colour, used to split its runs across
    image = np.full((480, 640, 3), (120, 130, 140), np.uint8)
    cv2.rectangle(image, (421, 231), (444, 248), (25, 25, 25), thickness=cv2.FILLED)
    cv2.rectangle(image, (421, 239), (444, 240), (105, 115, 125), thickness=cv2.FILLED)
    image = cv2.GaussianBlur(image, (0, 0), 0.8)
    a = math.radians(tilt_deg)
    plug = _plug_beyond(image, np.array([420.5, 239.5]), np.array([math.cos(a), math.sin(a)]),
                        8.0, GraspOptions(), np.array([235.0, 235.0, 235.0]))
    assert plug is not None
    assert abs(plug.end_uv[1] - 239.5) <= 1.0  # across: on the plug's midline
    assert abs(plug.connector_uv[1] - 239.5) <= 1.0



@pytest.mark.parametrize("min_plug_contrast", [0.12, 0.0])
def test_faint_grain_beyond_a_bare_tip_is_no_plug(min_plug_contrast):
    from sensorimotor.cable.grasp import GraspOptions, _plug_beyond

    # a bright cable (contrast 115) ends at u = 420.5; beyond it a patch the size of a
    # plug but only 12 grey levels off the table, like a wooden table's grain
    image = np.full((480, 640, 3), (120, 130, 140), np.uint8)
    cv2.rectangle(image, (421, 231), (444, 248), (108, 118, 128), thickness=cv2.FILLED)
    plug = _plug_beyond(image, np.array([420.5, 239.5]), np.array([1.0, 0.0]), 8.0,
                        GraspOptions(min_plug_contrast=min_plug_contrast),
                        np.array([235.0, 245.0, 255.0]))
    if min_plug_contrast > 0:
        assert plug is None
    else:  # without the contrast bound the grain passes the low threshold (the test's
        # own check that the patch is plug-like in every other respect)
        assert plug is not None


def test_highlight_slit_along_the_cable_is_filled_but_a_loop_hole_is_kept():
    # a saturated highlight as bright as the table pierces the mask along the cable's
    # middle: diamond-shaped specks, which leave plus-shaped holes after the mask's 3x3
    # closing (as seen in high light)
    line = np.stack([np.linspace(120.0, 420.0, 300), np.full(300, 240.0)], axis=1)
    image, _ = render_cable(line, 10, cable_colour=(60, 60, 200),
                            table_colour=(240, 240, 240))
    plain = segment_cable(image)
    for u in range(200, 330, 8):
        for du in range(-2, 3):
            for dv in range(-2 + abs(du), 3 - abs(du)):
                image[240 + dv, u + du] = 240
    seg = segment_cable(image)
    assert seg, str(seg)
    hierarchy = cv2.findContours(seg.mask.view(np.uint8), cv2.RETR_CCOMP,
                                 cv2.CHAIN_APPROX_NONE)[1]
    assert (hierarchy[0, :, 3] < 0).all()  # no hole left
    # measured as without the slit (its rim would count as outline: 2A/P far too small)
    assert abs(seg.width_px - plain.width_px) <= 0.5
    # a loop's hole is table, not a slit
    loop = _loop(30, 60)
    image, _ = render_cable(loop, 8)
    seg = segment_cable(image)
    assert seg, str(seg)
    hierarchy = cv2.findContours(seg.mask.view(np.uint8), cv2.RETR_CCOMP,
                                 cv2.CHAIN_APPROX_NONE)[1]
    assert (hierarchy[0, :, 3] >= 0).any()


def test_plug_behind_a_one_sample_blip_at_the_tip_is_still_found():
    from sensorimotor.cable.grasp import GraspOptions, find_connector

    # the tip's last column is off-colour (one flagged sample), then two samples of plain
    # cable, then the plug: the blip used to be taken for the (too short) connector
    image = np.full((480, 640, 3), (150, 150, 150), np.uint8)
    cv2.rectangle(image, (100, 236), (302, 243), (40, 40, 200), cv2.FILLED)  # 8 px cable
    cv2.rectangle(image, (282, 231), (299, 248), (90, 160, 90), cv2.FILLED)  # the plug
    image[236:244, 302] = (20, 20, 20)
    mask = np.any(image != 150, axis=2)
    line = np.stack([np.linspace(302.0, 100.0, 203), np.full(203, 239.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([40.0, 40.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found
    assert abs(con.connector_uv[0] - 291.6) <= 1.5 and abs(con.connector_uv[1] - 239.5) <= 1.0
