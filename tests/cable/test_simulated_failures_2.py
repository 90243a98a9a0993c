"""Hand-made cases for failures seen on simulated scenes (second set): the trace must not
jump across table from a plug to cable lying beyond it, and a plug beyond the mask is
found on a table whose shade varies across the plug."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import (
    GraspOptions,
    TraceOptions,
    arc_length,
    estimate_grasps,
    find_connector,
    trace_cable,
)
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


def _scene_with_plug(cable_bgr, plug_bgr, table_bgr=(120, 120, 120)):
    """A horizontal cable (8 px, u 100..400, v 240) with a plug (20 px wide, u 400..424)
    on a plain table; returns the image, the full mask and the centerline from the tip."""
    image = np.empty((480, 640, 3), np.uint8)
    image[:] = table_bgr
    image[236:245, 100:400] = cable_bgr
    image[230:251, 400:425] = plug_bgr
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:400] = True
    mask[230:251, 400:425] = True
    from_end = np.stack([np.linspace(424.0, 100.0, 325), np.full(325, 240.0)], axis=1)
    return image, mask, from_end


def test_connector_whose_mask_holds_only_its_inner_part_is_measured_whole():
    # a red plug on a brown table comes out of the background model ragged: the mask
    # holds a strip of its inner 11 px, no wider than the cable; beyond lies the rest
    # of the plug, of the same colour
    image, mask, from_end = _scene_with_plug((60, 170, 240), (40, 40, 200), (80, 120, 150))
    mask[:, 400:] = False
    mask[236:245, 400:411] = True
    from_end = from_end[from_end[:, 0] <= 410.0]
    got = find_connector(mask, image, from_end, 9.0, np.array([60.0, 170.0, 240.0]),
                         GraspOptions(), None, np.array([80.0, 120.0, 150.0]))
    assert got.found
    assert abs(got.end_uv[0] - 424.5) <= 2.0
    assert abs(got.connector_uv[0] - 412.0) <= 2.0  # the whole plug's centre


def test_connector_is_the_wide_run_where_the_cable_brightens_towards_it():
    # the cable lies in shade except for its last 28 px before the plug: its colour
    # there differs from the shaded rest by more than a connector's colour step, but
    # the plug is the wide run only
    image, mask, from_end = _scene_with_plug((40, 90, 40), (200, 60, 60))
    image[236:245, 372:400] = (110, 230, 110)
    got = find_connector(mask, image, from_end, 9.0, np.array([40.0, 90.0, 40.0]),
                         GraspOptions(), None, np.array([120.0, 120.0, 120.0]))
    assert got.found
    assert abs(got.length_px - 25.0) <= 3.0
    assert abs(got.connector_uv[0] - 412.0) <= 2.0


@pytest.mark.parametrize("sharp", [False, True])
def test_soft_shade_beyond_a_bare_tip_is_no_plug_but_a_dark_block_is(sharp):
    # beyond a bare tip lies a dark patch of table 90 grey levels deep: a soft shade
    # (a Gaussian, sigma 12 px, 20 px beyond the tip), which stands out from a plane
    # fitted to the table around it but fades out over many pixels, or a block as dark
    # with sharp faces (a plug the mask missed)
    image = np.full((480, 640, 3), 150.0)
    image[236:245, 100:420] = (40, 200, 230)
    if sharp:
        image[230:251, 420:446] -= 90.0
    else:
        yy, xx = np.mgrid[0:480, 0:640]
        image -= 90.0 * np.exp(-((xx - 440.0) ** 2 + (yy - 240.0) ** 2) / 288.0)[..., None]
    image = np.clip(image, 0, 255).astype(np.uint8)
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:420] = True
    from_end = np.stack([np.linspace(419.0, 100.0, 320), np.full(320, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, np.array([40.0, 200.0, 230.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert got.found == sharp
    if sharp:
        assert abs(got.end_uv[0] - 445.5) <= 2.0
    else:
        assert abs(got.end_uv[0] - 419.5) <= 2.0


def test_plug_face_is_found_by_colour_where_the_mask_ends_short_of_it():
    # the mask holds the plug (wide, u 400..424) but for its last 7 px (a lighter part
    # dropped out of it): the face is where the colour turns from the plug's to the
    # table's, not where the mask ends
    image, mask, from_end = _scene_with_plug((40, 90, 40), (200, 60, 60))
    mask[:, 418:] = False
    from_end = from_end[from_end[:, 0] <= 417.0]
    got = find_connector(mask, image, from_end, 9.0, np.array([40.0, 90.0, 40.0]),
                         GraspOptions(), None, np.array([120.0, 120.0, 120.0]))
    assert got.found
    assert abs(got.end_uv[0] - 424.5) <= 1.0
    assert abs(got.connector_uv[0] - 412.0) <= 1.5


@pytest.mark.parametrize("sharp", [False, True])
def test_colour_drift_into_light_is_no_connector_but_a_coloured_sleeve_is(sharp):
    # a cable (9 px) whose last 40 px run out of shade into light, its colour turning
    # gradually from the shaded rest's to a much brighter one: no connector; the same
    # colours in a step (a sleeve as narrow as the cable, 25 px long) are one
    image = np.full((480, 640, 3), 120, np.uint8)
    dark, light = np.array([40.0, 90.0, 40.0]), np.array([110.0, 230.0, 110.0])
    image[236:245, 100:400] = dark.astype(np.uint8)
    for u in range(360, 400):
        f = 1.0 if (sharp and u >= 375) else (0.0 if sharp else (u - 360) / 39.0)
        image[236:245, u] = np.round(dark + f * (light - dark)).astype(np.uint8)
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:400] = True
    from_end = np.stack([np.linspace(399.0, 100.0, 300), np.full(300, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, dark, GraspOptions(), None,
                         np.array([120.0, 120.0, 120.0]))
    assert got.found == sharp
    assert abs(got.end_uv[0] - 399.5) <= 1.5


def test_plug_beyond_the_mask_whose_face_lies_at_the_end_of_the_look_ahead():
    # a dark plug the mask misses, its far face (u = 636.5) three pixels from the
    # picture's border: the look-ahead, shortened to stay inside the picture, ends just
    # past the face, which must count as seen
    image = np.full((480, 640, 3), 150, np.uint8)
    image[236:245, 300:600] = (40, 200, 230)
    image[231:250, 603:637] = (30, 30, 30)
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 300:600] = True
    from_end = np.stack([np.linspace(599.0, 300.0, 300), np.full(300, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, np.array([40.0, 200.0, 230.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert got.found
    assert abs(got.end_uv[0] - 636.5) <= 1.5
