"""Accuracy fixes of the cable pipeline, each on a hand-made image that failed before."""

import cv2
import numpy as np

from sensorimotor.cable import (
    CableOptions,
    GraspOptions,
    SegmentOptions,
    background_score,
    estimate_grasps,
    find_connector,
    grasp_tangent,
    segment_cable,
    undirected_angle_deg,
)
from sensorimotor.sim.cables import render_cable


def _s_curve() -> np.ndarray:
    u = np.linspace(60.0, 580.0, 300)
    return np.stack([u, 240.0 + 80.0 * np.sin((u - 60.0) / 520.0 * 2.0 * np.pi)], axis=1)


def _shaded(image: np.ndarray, from_u: int, factor: float, rng: np.random.Generator
            ) -> np.ndarray:
    """The picture with a soft-edged shadow (light times ``factor``) right of ``from_u``."""
    shade = np.ones(image.shape[:2])
    shade[:, from_u:] = factor
    shade = cv2.GaussianBlur(shade, (0, 0), 6.0)
    noisy = image * shade[:, :, None] + rng.normal(0.0, 2.0, image.shape)
    return np.clip(noisy, 0, 255).astype(np.uint8)


def test_a_cable_running_into_a_shadow_is_segmented_to_its_end():
    # a yellow cable on a blue-grey table, its right half under a shadow of 0.35: the
    # background residue there is a third of the lit half's, and one threshold for the
    # whole picture cut the cable at the shadow's edge (60 % of the mask, the end 200 px
    # off); lifted by the light's inverse, the whole cable comes out
    centerline = _s_curve()
    image, mask = render_cable(centerline, 8.0, cable_colour=(200, 200, 60),
                               table_colour=(120, 140, 160))
    shaded = _shaded(image, 330, 0.35, np.random.default_rng(0))
    seg = segment_cable(shaded)
    assert seg and seg.method == "background"
    assert (seg.mask & mask).sum() / mask.sum() > 0.97
    result = estimate_grasps(shaded)
    assert result
    ends = sorted((e.end_uv for e in result.ends), key=lambda p: p[0])
    assert np.hypot(*(ends[0] - centerline[0])) < 3.0
    assert np.hypot(*(ends[1] - centerline[-1])) < 3.0
    # without the lift, the shaded half is lost
    plain = segment_cable(shaded, SegmentOptions(max_shade_gain=1.0))
    assert (plain.mask & mask).sum() / mask.sum() < 0.8
    lost = estimate_grasps(shaded, CableOptions(segment=SegmentOptions(max_shade_gain=1.0)))
    assert min(np.hypot(*(e.end_uv - centerline[-1])) for e in lost.ends) > 50.0


def test_evenly_lit_pictures_are_not_lifted():
    # the table's own clouding stays above the knee: the score is the plain residue, bit
    # for bit
    rng = np.random.default_rng(3)
    image, mask = render_cable(_s_curve(), 7.0, cable_colour=(40, 40, 200),
                            table_colour=(150, 150, 150))
    cloud = cv2.resize(rng.normal(0.0, 1.0, (6, 8)), (640, 480), interpolation=cv2.INTER_CUBIC)
    image = np.clip(image + 10.0 * cloud[:, :, None] + rng.normal(0, 2.0, image.shape),
                    0, 255).astype(np.uint8)
    np.testing.assert_array_equal(background_score(image, max_shade_gain=3.0),
                                  background_score(image, max_shade_gain=1.0))
    # ... while a shadow of 0.4 is, to the knee's 0.6 of the lit table (1.5 times)
    shaded = _shaded(image, 330, 0.4, rng)
    lifted = background_score(shaded, max_shade_gain=3.0)
    plain = background_score(shaded, max_shade_gain=1.0)
    assert np.all(lifted >= plain)
    cable = mask.copy()
    cable[:, :400] = False
    ratio = np.median(lifted[cable].astype(float)) / np.median(plain[cable].astype(float))
    assert 1.35 < ratio < 1.65
    lit = mask.copy()
    lit[:, 300:] = False
    np.testing.assert_array_equal(lifted[lit], plain[lit])


def test_segment_options_check_the_shade_lift():
    for bad in ({"max_shade_gain": 0.5}, {"max_shade_gain": 9.0}, {"shade_knee": 0.0},
                {"shade_knee": 1.5}):
        try:
            SegmentOptions(**bad)
        except ValueError as err:
            assert next(iter(bad)) in str(err)
        else:
            raise AssertionError(f"accepted {bad}")


def test_a_plug_with_a_narrow_band_is_measured_to_its_inner_face():
    # a dark plug 24 px long, 18 px wide, whose mask narrows to the cable's 8 px over 5 px
    # 9 px from its face (a lighter ridge, a hole): its width cue split in two, and the
    # first part alone (10 px) was taken for the plug, its centre 7.5 px off; the
    # narrow band is still of the plug's colour, so it is the plug
    mask = np.zeros((200, 300), bool)
    mask[96:104, 40:281] = True
    mask[91:109, 40:64] = True
    mask[91:96, 49:54] = False
    mask[104:109, 49:54] = False
    image = np.full((200, 300, 3), 150, np.uint8)
    image[mask] = (40, 40, 200)
    plug = np.zeros_like(mask)
    plug[91:109, 40:64] = True
    image[plug & mask] = (30, 30, 30)
    line = np.stack([np.linspace(40.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([40.0, 40.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found
    assert np.hypot(*(con.connector_uv - [51.5, 99.5])) < 1.0
    assert abs(con.length_px - 24.0) < 1.5


def test_a_mask_split_along_the_cable_does_not_bend_the_tangent():
    # a straight cable 11 px wide at 30 degrees whose mask is split along its length
    # over 14 px at the grasp point (a highlight or a dark core as light as the table):
    # the cross-sections there held one strip 6 px wide, whose middle lies 2.5 px aside;
    # re-centred on it the grasp point moved aside and the spline through the step tilted
    # the tangent by 3.4 degrees. Those sections are dropped like a crossing's.
    h, w = 300, 400
    ang = np.radians(30.0)
    d = np.array([np.cos(ang), np.sin(ang)])
    n = np.array([-d[1], d[0]])
    tip = np.array([60.0, 60.0])
    vv, uu = np.mgrid[0:h, 0:w]
    rel = np.stack([uu - tip[0], vv - tip[1]], axis=-1)
    along, across = rel @ d, rel @ n
    mask = (along >= 0) & (along <= 300) & (np.abs(across) <= 5.0)
    mask &= ~((along >= 35) & (along <= 49) & (across >= 0.5) & (across <= 3.5))
    line = tip + np.arange(0.0, 301.0, 10.0)[:, None] * d
    grasp_uv, tangent, _ = grasp_tangent(mask, line, 40.0, 10.0, GraspOptions())
    assert np.hypot(*(grasp_uv - (tip + 40.0 * d))) < 0.5
    assert abs(undirected_angle_deg(tangent.direction) - 30.0) < 0.5
    assert abs(float(np.dot(grasp_uv - tip, n))) < 0.5


def test_a_plug_colour_bleeding_past_its_shoulder_is_not_the_plug():
    # a dark plug 24 px long and 18 px wide on an 8 px red cable, its colour running on
    # 7 px into the cable behind its shoulder (blur and JPEG's halved chroma smear it):
    # the colour run (31 px) was taken over the width run (24 px) as it ended within a
    # cable width of it, and the centre came out 3.6 px too far in
    mask = np.zeros((200, 300), bool)
    mask[96:104, 40:281] = True
    mask[91:109, 40:64] = True
    image = np.full((200, 300, 3), 150, np.uint8)
    image[mask] = (40, 40, 200)
    image[91:109, 40:64] = (30, 30, 30)
    image[96:104, 64:71] = (35, 35, 60)
    line = np.stack([np.linspace(40.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([40.0, 40.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found
    assert np.hypot(*(con.connector_uv - [51.5, 99.5])) < 1.0


def test_the_centerline_starts_at_the_tip_of_its_own_end():
    # a trace whose end curls back under its tip: the refined tip (1 px beyond and 3 px
    # aside) lies nearer the returning stretch than the end's first chord, and projected
    # onto the whole line it cut the centerline down to its last 40 px (on the bench the
    # other end's grasp then found no cable and the whole result was lost)
    from sensorimotor.cable.pipeline import _start_at_tip

    line = np.array([[100.0, 100.0], [150.0, 100.0], [150.0, 120.0], [98.0, 104.0],
                     [60.0, 104.0]])
    widths = np.array([8.0, 8.0, 8.0, 8.0, 8.0])
    wide = np.zeros(5, bool)
    out, w, f = _start_at_tip(line, widths, wide, np.array([99.0, 103.0]), 16.0)
    np.testing.assert_array_equal(out[0], [99.0, 103.0])
    np.testing.assert_array_equal(out[1:], line[1:])
    assert len(w) == len(f) == len(out)


def test_a_plug_found_beyond_the_plain_mask_beats_a_shorter_one_in_the_closed_mask():
    # a dark plug 24 x 18 px whose mask holds its inner 12 px only, split by two slits
    # beside a core as wide as the cable: in the plain mask the split runs read narrow,
    # and the rest of the plug was found beyond the mask's end, at its true face; the
    # closed mask joins the slits, reads the inner part as the whole plug and ends there
    # (12 px short, its centre 6 px off), and it was preferred
    mask = np.zeros((200, 300), bool)
    mask[96:104, 64:281] = True
    image = np.full((200, 300, 3), 150, np.uint8)
    image[mask] = (40, 40, 200)
    image[91:109, 40:64] = (30, 30, 30)
    mask[91:109, 52:64] = True
    mask[94:96, 52:64] = False
    mask[104:106, 52:64] = False
    line = np.stack([np.linspace(52.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([40.0, 40.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found
    assert abs(con.end_uv[0] - 39.5) < 1.0
    assert np.hypot(*(con.connector_uv - [51.5, 99.5])) < 1.0


def test_a_colour_drift_with_a_short_gap_is_no_plug():
    # a cable whose colour strays from its own for its last 12 px, comes back for 3 px
    # and strays again for 20 px (a highlight wandering across it): the first stretch
    # ended in a sharp step, so it passed for a plug of the cable's width
    mask = np.zeros((200, 300), bool)
    mask[96:104, 40:281] = True
    image = np.full((200, 300, 3), 150, np.uint8)
    image[mask] = (200, 90, 30)
    image[96:104, 40:52] = (255, 150, 30)
    image[96:104, 55:75] = (255, 150, 30)
    line = np.stack([np.linspace(40.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([200.0, 90.0, 30.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert not con.found
    assert abs(con.end_uv[0] - 39.5) < 1.0
    # a plug of colour alone, the cable plain behind it, is still one
    image[96:104, 55:75] = (200, 90, 30)
    con = find_connector(mask, image, line, 8.0, np.array([200.0, 90.0, 30.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found and con.cue == "colour"
    assert np.hypot(*(con.connector_uv - [45.5, 99.5])) < 1.0
