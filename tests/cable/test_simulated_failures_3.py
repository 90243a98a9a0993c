"""Hand-made cases for failures seen on simulated scenes (third set): a plug beyond the
mask whose highlight along its axis matches the table's colour, and the centerline
re-centred near a hooked end before the grasp point is measured along it."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import GraspOptions, find_connector, grasp_tangent, recentre_near_end


@pytest.mark.parametrize("stripe", [False, True])
def test_plug_beyond_the_mask_with_a_highlight_of_table_colour_along_its_axis(stripe):
    # a light cable (9 px) on a grey table ends in a dark plug (19 px wide, u 420..445)
    # the mask misses; with ``stripe`` the plug's middle 5 px (its highlight) are as grey
    # as the table: the axis alone reads no plug there, its flanks do
    image = np.full((480, 640, 3), 130, np.uint8)
    image[236:245, 100:420] = (250, 250, 250)
    image[231:250, 420:446] = (50, 50, 50)
    if stripe:
        image[238:243, 420:446] = (128, 128, 128)
    mask = np.zeros((480, 640), dtype=bool)
    mask[236:245, 100:420] = True
    from_end = np.stack([np.linspace(419.0, 100.0, 320), np.full(320, 240.0)], axis=1)
    got = find_connector(mask, image, from_end, 9.0, np.array([250.0, 250.0, 250.0]),
                         GraspOptions(), None, np.array([130.0, 130.0, 130.0]))
    assert got.found
    assert abs(got.end_uv[0] - 445.5) <= 1.5
    assert abs(got.connector_uv[0] - 433.0) <= 2.0


def _hook(radius: float = 30.0, width: float = 9.0):
    """A cable bent through a quarter circle right at its end: mask, true centre line
    from the tip (dense), and a coarse trace of it whose vertices lie 3 px inside the
    bend, about 15 px apart (a trace's chords cutting the corner)."""
    yy, xx = np.mgrid[0:480, 0:640].astype(np.float64)
    cx, cy = 300.0, 200.0
    r = np.hypot(xx - cx, yy - cy)
    ang = np.arctan2(yy - cy, xx - cx)
    mask = (np.abs(r - radius) <= width / 2) & (ang >= 0.0) & (ang <= np.pi / 2)
    # the straight rest of the cable going left from the arc's end at angle pi/2
    mask |= (np.abs(yy - (cy + radius)) <= width / 2) & (xx <= cx) & (xx >= 100)
    a = np.linspace(0.0, np.pi / 2, 200)
    arc = np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1)
    rest = np.stack([np.linspace(cx - 1.0, 100.0, 200), np.full(200, cy + radius)], axis=1)
    truth = np.vstack([arc, rest])
    coarse_a = np.linspace(0.0, np.pi / 2, 4)
    coarse = np.stack([cx + (radius - 3.0) * np.cos(coarse_a),
                       cy + (radius - 3.0) * np.sin(coarse_a)], axis=1)
    coarse[0] = arc[0]
    coarse = np.vstack([coarse, rest[::20]])
    return mask, truth, coarse


def test_recentring_moves_a_corner_cutting_trace_onto_the_cable_middle():
    mask, truth, coarse = _hook()
    got = recentre_near_end(mask, coarse, 60.0, 9.0, 2.0)
    assert np.allclose(got[0], coarse[0])
    # every re-centred point within the stretch lies on the true centre line, ~0.5 px
    from_tip = got[1:][np.hypot(*(got[1:] - coarse[0]).T) < 40.0]
    d = np.min(np.hypot(*(from_tip[:, None, :] - truth[None, :, :]).transpose(2, 0, 1)),
               axis=1)
    assert from_tip.shape[0] >= 10
    assert np.max(d) <= 1.0


@pytest.mark.parametrize("passes", [0, 1])
def test_grasp_angle_on_a_hooked_end_needs_the_recentring(passes):
    # the grasp point 40 px from the tip lies on the arc (its length is 47 px); the
    # coarse trace runs 3 px inside it: along its chords the arc comes out short, the
    # grasp point lands further on and its direction several degrees off
    mask, _, coarse = _hook()
    got = grasp_tangent(mask, coarse, 40.0, 9.0, GraspOptions(recentre_passes=passes))
    assert got is not None
    _, tangent, _ = got
    a = 40.0 / 30.0  # the true grasp point's angle on the arc, radians
    true_dir = np.array([np.sin(a), -np.cos(a)])  # towards the tip
    err = np.degrees(np.arccos(min(1.0, abs(float(tangent.direction @ true_dir)))))
    if passes:
        assert err <= 3.0
    else:
        assert err > 3.0  # the case the re-centring is for


def test_recentring_ignores_sections_the_picture_border_cuts_short():
    # a straight cable (9 px) leaving the picture's left border at 60 degrees; the trace
    # runs 3 px beside its middle (so the re-centring acts). Sections within reach of the
    # border see part of the cable only: their middles would pull the line off the
    # cable's, so they are dropped and the points kept there come from the sections
    # further in
    yy, xx = np.mgrid[0:480, 0:640].astype(np.float64)
    d = np.array([np.cos(np.radians(60.0)), np.sin(np.radians(60.0))])
    nrm = np.array([-d[1], d[0]])
    p0 = np.array([0.0, 100.0])
    across = (xx - p0[0]) * nrm[0] + (yy - p0[1]) * nrm[1]
    mask = np.abs(across) <= 4.5
    t = np.arange(0.0, 200.0, 15.0)
    coarse = p0 + t[:, None] * d + 3.0 * nrm
    got = recentre_near_end(mask, coarse, 80.0, 9.0, 2.0)
    moved = got[1:][(got[1:] - p0) @ d < 80.0]
    assert moved.shape[0] >= 10
    off = (moved - p0) @ nrm
    assert np.max(np.abs(off)) <= 0.75


@pytest.mark.parametrize("with_mask", [False, True])
def test_plug_beyond_the_mask_with_the_cables_own_loop_around_the_look_ahead(with_mask):
    # a dark cable (9 px) ends at u = 420 in a light plug (u 421..444) the mask misses;
    # its own loop runs round the look-ahead, above it (v 206..214) and across its far
    # end (u 474..482): more than half of the patch's border, where the table is fitted,
    # lies on cable. Fitted off the cable's mask, the table (and the plug) come out right
    from sensorimotor.cable.grasp import _plug_beyond

    image = np.full((480, 640, 3), 150, np.uint8)
    mask = np.zeros((480, 640), dtype=bool)
    for v0, v1, u0, u1 in ((236, 244, 100, 420), (206, 214, 380, 482), (206, 290, 474, 482)):
        image[v0:v1 + 1, u0:u1 + 1] = 30
        mask[v0:v1 + 1, u0:u1 + 1] = True
    image[231:249, 421:445] = 200
    plug = _plug_beyond(image, np.array([420.5, 240.0]), np.array([1.0, 0.0]), 9.0,
                        GraspOptions(), np.array([30.0, 30.0, 30.0]),
                        mask if with_mask else None)
    if with_mask:
        assert plug is not None
        assert abs(plug.end_uv[0] - 444.5) <= 1.5
    else:  # the case the mask is for: no plug, or one running on to the loop
        assert plug is None or abs(plug.end_uv[0] - 444.5) > 1.5


def test_plug_whose_mask_is_split_by_its_highlight_is_measured_on_its_midline():
    # a cable (9 px, v 236..244) ends in a plug 19 px wide (v 231..249, u 400..424)
    # whose highlight along its axis (v 239..241, as light as the table) is no part of
    # the mask: two prongs open at the far face. The trace runs up one prong
    image = np.full((480, 640, 3), 150, np.uint8)
    image[236:245, 100:400] = (40, 90, 40)
    image[231:250, 400:425] = (200, 60, 60)
    image[239:242, 402:425] = 150
    mask = np.all(image != 150, axis=2)
    from_end = np.stack([np.linspace(424.0, 100.0, 325), np.full(325, 240.0)], axis=1)
    from_end[:30, 1] = 235.0  # along the upper prong
    got = find_connector(mask, image, from_end, 9.0, np.array([40.0, 90.0, 40.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert got.found
    assert abs(got.end_uv[1] - 240.0) <= 1.0  # across: on the plug's midline
    assert abs(got.end_uv[0] - 424.5) <= 1.5
    assert abs(got.connector_uv[1] - 240.0) <= 1.0


@pytest.mark.parametrize("v", [240, 458])
def test_plug_beyond_the_mask_near_the_pictures_border(v):
    # a dark plug (19 px wide, u 421..444) the mask misses at the end of a light cable
    # running along the picture's bottom border 21 px above it (v = 458): the look-ahead
    # three widths to each side of the axis would leave the picture, two widths do not
    from sensorimotor.cable.grasp import _plug_beyond

    image = np.full((480, 640, 3), 150, np.uint8)
    image[v - 4:v + 5, 100:421] = (40, 200, 230)
    image[v - 9:v + 10, 421:445] = (30, 30, 30)
    mask = np.zeros((480, 640), dtype=bool)
    mask[v - 4:v + 5, 100:421] = True
    plug = _plug_beyond(image, np.array([420.5, float(v)]), np.array([1.0, 0.0]), 9.0,
                        GraspOptions(), np.array([40.0, 200.0, 230.0]), mask)
    assert plug is not None
    assert abs(plug.end_uv[0] - 444.5) <= 1.5
    assert abs(plug.end_uv[1] - v) <= 1.0
