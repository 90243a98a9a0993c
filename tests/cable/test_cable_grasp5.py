"""Hand-made cases for failures seen on simulated scenes (fifth set): the grasp tangent
where another strand lies against the cable."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import GraspOptions, grasp_tangent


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
