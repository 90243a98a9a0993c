"""Local tangents: J^T n against the paper's closed forms (types I, II, III) and finite
differences, across the singular elbow angles t2 = 0 and pi."""

import numpy as np
import pytest

from sensorimotor.planning.arm import Arm, body_jacobians, body_points
from sensorimotor.planning.tangent import (
    adjugate,
    contact_types,
    cspace_normals,
    rot90,
    tangent_type1,
    tangent_type2,
    tangent_type3,
    tangents,
)

ARM = Arm((0.432, 0.37))
SINGULAR = [0.0, np.pi, -np.pi, 1e-7, -1e-7, np.pi - 1e-7, np.pi + 1e-7]


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _configurations(rng, n):
    t = rng.uniform(-np.pi, np.pi, size=(n, 2))
    t[: len(SINGULAR), 1] = SINGULAR  # straight and folded elbows
    return t


def _fd_gradient(theta, link, offset, q, h=1e-6):
    """Finite-difference gradient of |p(theta) - q| for one body point."""
    grad = np.zeros(2)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fp = np.linalg.norm(body_points(ARM, theta + e, link, offset)[0] - q)
        fm = np.linalg.norm(body_points(ARM, theta - e, link, offset)[0] - q)
        grad[j] = (fp - fm) / (2 * h)
    return grad


@pytest.mark.parametrize("link, offset", [(0, 0.2), (0, 0.432), (1, 0.0), (1, 0.15),
                                          (1, 0.37)])
def test_jtn_matches_finite_differences(link, offset):
    rng = np.random.default_rng(1)
    for theta in _configurations(rng, 40):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        lk, off = np.array([link]), np.array([offset])
        p = body_points(ARM, theta, lk, off)[0]
        q = p - 0.05 * n  # an obstacle point 5 cm away, n points from it to the arm
        g = cspace_normals(ARM, theta, lk, off, n[None])[0]
        fd = _fd_gradient(theta, lk, off, q)
        np.testing.assert_allclose(g, fd, atol=2e-6)
        t = tangents(ARM, theta, lk, off, n[None])[0]
        if np.linalg.norm(g) > 1e-6:
            assert abs(t @ fd) < 1e-5  # moving along the tangent keeps the distance
            assert np.linalg.norm(t) == pytest.approx(1.0)


def test_type_one_and_elbow_move_t2_only():
    rng = np.random.default_rng(2)
    for theta in _configurations(rng, 30):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        for link, offset in ((0, 0.1), (0, 0.3), (0, ARM.l1), (1, 0.0)):
            t = tangents(ARM, theta, np.array([link]), np.array([offset]), n[None])[0]
            if np.linalg.norm(t) > 0:
                assert abs(_cross(t, tangent_type1(theta))) < 1e-9
                assert abs(t[0]) < 1e-9


def test_type_two_closed_form_including_infinite_slope():
    rng = np.random.default_rng(3)
    thetas = _configurations(rng, 40)
    # where l = -l1 cos t2 the slope d t1/d t2 = -l / (l + l1 cos t2) is infinite
    l_inf = 0.2
    thetas[-1, 1] = np.arccos(-l_inf / ARM.l1)
    for k, theta in enumerate(thetas):
        l = l_inf if k == len(thetas) - 1 else rng.uniform(0.01, ARM.l2)
        u12 = np.array([np.cos(theta.sum()), np.sin(theta.sum())])
        for side in (1, -1):
            n = side * rot90(u12)  # normal to link 2
            t = tangents(ARM, theta, np.array([1]), np.array([l]), n[None])[0]
            closed = tangent_type2(ARM, theta, l)
            assert np.all(np.isfinite(t))
            assert abs(_cross(t, closed / np.linalg.norm(closed))) < 1e-9
            if abs(l + ARM.l1 * np.cos(theta[1])) > 1e-3:
                slope = -l / (l + ARM.l1 * np.cos(theta[1]))
                assert t[0] / t[1] == pytest.approx(slope, rel=1e-7, abs=1e-9)
    t = tangents(ARM, thetas[-1], np.array([1]), np.array([l_inf]),
                 rot90(np.array([[np.cos(thetas[-1].sum()), np.sin(thetas[-1].sum())]])))[0]
    assert abs(t[1]) < 1e-9 and abs(abs(t[0]) - 1) < 1e-9  # pure t1 motion


def test_type_three_adjugate_equals_rotated_jtn_and_is_continuous_through_singularity():
    rng = np.random.default_rng(4)
    for theta in _configurations(rng, 40):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        g = cspace_normals(ARM, theta, np.array([1]), np.array([ARM.l2]), n[None])[0]
        np.testing.assert_allclose(tangent_type3(ARM, theta, n), rot90(g), atol=1e-12)
    # J^-1 n_perp flips sign across t2 = 0; the adjugate form does not
    n = np.array([0.3, 0.95]) / np.linalg.norm([0.3, 0.95])
    before, after = np.array([0.4, -1e-4]), np.array([0.4, 1e-4])
    adj_b, adj_a = tangent_type3(ARM, before, n), tangent_type3(ARM, after, n)
    assert adj_b @ adj_a > 0
    jb = body_jacobians(ARM, before, np.array([1]), np.array([ARM.l2]))[0]
    ja = body_jacobians(ARM, after, np.array([1]), np.array([ARM.l2]))[0]
    inv_b, inv_a = np.linalg.solve(jb, rot90(n)), np.linalg.solve(ja, rot90(n))
    assert inv_b @ inv_a < 0
    # wherever J is invertible, adj(J) = det(J) J^-1
    j = body_jacobians(ARM, np.array([0.3, 1.1]), np.array([1]), np.array([ARM.l2]))[0]
    np.testing.assert_allclose(adjugate(j), np.linalg.det(j) * np.linalg.inv(j), atol=1e-12)


def test_contact_types():
    types = contact_types(ARM, np.array([0, 0, 1, 1, 1]), np.array([0.1, ARM.l1, 0.0, 0.2,
                                                                    ARM.l2]))
    assert types.tolist() == ["I", "elbow", "elbow", "II", "III"]
