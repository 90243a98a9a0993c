"""Hand-made cases for failures seen on simulated scenes (fifth set): the grasp tangent
where another strand lies against the cable, and a plug beyond a bare tip that is a
shade of the table."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import GraspOptions, find_connector, grasp_tangent


@pytest.mark.parametrize("factor", [0.0, GraspOptions().single_width_factor])
def test_grasp_tangent_follows_its_own_strand_where_another_lies_against_it(factor):
    # a straight cable (9 px, along v = 240, tip at u = 100); another strand overlaps its
    # lower edge by 6 px from u = 142 to 163, just past the grasp point (u = 140): the
    # runs there read 12 px (under the 1.3 widths a crossing reads) with their middles
    # 1.5 px low, and pulled the tangent 5.8 degrees round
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
        assert err > 5.0  # the case the width check is for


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
