"""Several contacts, distance keeping and the no-free-tangent (pocket) rule."""

import numpy as np
import pytest

from sensorimotor.planning.contacts import follow_direction, keep_clear
from sensorimotor.planning.planner import fuse_readings

D0 = 0.04


def _unit(a):
    return np.array([np.cos(a), np.sin(a)])


@pytest.mark.parametrize("side", [1, -1])
def test_single_contact_distance_keeping(side):
    g = np.array([[0.0, 0.5]])  # obstacle below in (t1, t2): free space towards +t2
    at = follow_direction(g, np.array([D0]), side, D0, gain=0.8, tolerance=0.17)
    np.testing.assert_allclose(at.direction, [-side, 0.0], atol=1e-12)  # pure tangent
    far = follow_direction(g, np.array([1.5 * D0]), side, D0, 0.8, 0.17).direction
    near = follow_direction(g, np.array([0.5 * D0]), side, D0, 0.8, 0.17).direction
    assert far[1] < 0 < near[1]  # turned towards the obstacle when far, away when near
    assert far[0] * -side > 0 and near[0] * -side > 0  # still moving along it


def test_concave_corner_takes_the_tangent_that_leaves_the_other_contact():
    # a floor (normal +t2) and a wall ahead (normal -t1), both at the nominal distance
    g = np.array([[0.0, 1.0], [-1.0, 0.0]])
    choice = follow_direction(g, np.array([D0, D0]), -1, D0, 0.8, 0.17)
    assert choice.free and choice.contact == 1
    v = choice.direction
    assert np.all(g @ v >= -1e-9)  # approaches neither contact
    np.testing.assert_allclose(v, [0.0, 1.0], atol=1e-9)  # climbs the wall


@pytest.mark.parametrize("side", [1, -1])
def test_narrowing_pocket_turns_back_out(side):
    """Two walls closing in (a pocket narrower than twice the nominal distance, open to +t1):
    of the two tangents exactly one moves away from the other wall, the way out."""
    g = np.stack([_unit(np.deg2rad(80)), _unit(np.deg2rad(-80))])
    choice = follow_direction(g, np.array([0.8 * D0, 0.8 * D0]), side, D0, 0.8, 0.02)
    assert choice.free
    assert choice.direction[0] > 0.9  # out of the mouth
    assert np.all(g @ choice.direction >= -1e-9)


def test_boxed_in_has_no_free_tangent():
    g = np.stack([_unit(0.0), _unit(2 * np.pi / 3), _unit(4 * np.pi / 3)])
    choice = follow_direction(g, np.full(3, 0.8 * D0), 1, D0, 0.8, 0.02)
    assert not choice.free
    assert np.linalg.norm(choice.direction) == pytest.approx(1.0)


def test_keep_clear_removes_approach_and_backs_away_when_boxed_in():
    g = np.stack([_unit(0.0), _unit(np.pi / 2)])
    v = keep_clear(_unit(np.deg2rad(200)), g, np.array([0.5 * D0, 0.5 * D0]), D0)
    assert np.all(g @ v >= -1e-9)
    free = keep_clear(_unit(1.0), g, np.array([2 * D0, 2 * D0]), D0)
    np.testing.assert_allclose(free, _unit(1.0))


def test_fusion_merges_one_surface_seen_by_a_fan_but_not_the_other_side():
    # three tip sensors (axes 0, 45, 90 deg) see one wall; a link sensor pair sees two sides
    link = np.array([1, 1, 1, 1, 1])
    offset = np.array([0.4, 0.4, 0.4, 0.2, 0.2])
    toward = np.stack([_unit(0.0), _unit(np.pi / 4), _unit(np.pi / 2), _unit(np.pi / 2),
                       _unit(-np.pi / 2)])
    dist = np.array([0.035, 0.03, 0.038, 0.05, 0.06])
    _, off, tw, d = fuse_readings(link, offset, toward, dist)
    assert len(d) == 3  # the fan became one contact, the pair stayed two
    tip = np.flatnonzero(off == 0.4)[0]
    assert d[tip] == pytest.approx(0.03)
    np.testing.assert_allclose(tw[tip], _unit(np.pi / 4), atol=1e-9)  # mean axis
