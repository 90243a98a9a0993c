"""Local tangents to obstacle images in configuration space, one computation for all contacts.

A body point ``p(theta)`` at distance ``d`` from an obstacle, with the unit normal ``n``
pointing from the obstacle to the point, has ``d d = n^T J d theta``: the
configuration-space normal of the obstacle image is ``g = J^T n`` and the local tangent is
``g`` turned by a right angle (Cheung and Lumelsky 1988, section III). Tangents are kept as
vectors, never as slopes: the slope ``d t1 / d t2`` of a type II contact is infinite where
``l = -l1 cos t2``.

The paper's closed forms are special cases:

- type I (the obstacle presses on link 1): ``g = (s n.u1perp, 0)``, the tangent is pure
  ``t2`` motion, ``d t1 = 0``; an elbow contact is the same (``s = l1``);
- type II (on link 2, ``l`` from the elbow, ``n`` normal to the link):
  ``d t1 / d t2 = -l / (l + l1 cos t2)``;
- type III (the tip, any ``n``): the tip must move along the obstacle, ``J t ~ n_perp``,
  i.e. ``t ~ J^-1 n_perp``; ``J^-1`` is singular at ``t2 = 0, pi`` and flips sign there,
  the adjugate ``adj(J) n_perp`` does not, and equals ``R90 J^T n`` exactly.
"""

from __future__ import annotations

import numpy as np

from sensorimotor.planning.arm import Arm, body_jacobians, cspace_gradients

__all__ = ["adjugate", "contact_types", "cspace_normals", "rot90", "tangent_type1",
           "tangent_type2", "tangent_type3", "tangents"]


def rot90(v: np.ndarray) -> np.ndarray:
    """Turn vectors (..., 2) a quarter turn counter-clockwise."""
    v = np.asarray(v, dtype=float)
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def adjugate(jac: np.ndarray) -> np.ndarray:
    """Adjugates (..., 2, 2) of 2 x 2 matrices: ``adj(J) J = det(J) I``."""
    out = np.empty_like(jac)
    out[..., 0, 0] = jac[..., 1, 1]
    out[..., 1, 1] = jac[..., 0, 0]
    out[..., 0, 1] = -jac[..., 0, 1]
    out[..., 1, 0] = -jac[..., 1, 0]
    return out


def cspace_normals(arm: Arm, theta: np.ndarray, link: np.ndarray, offset: np.ndarray,
                   normal: np.ndarray) -> np.ndarray:
    """Configuration-space normals ``g = J^T n`` (K, 2) of contacts at ``(link, offset)``
    (K,) with workspace normals ``normal`` (K, 2) (obstacle towards the arm)."""
    return cspace_gradients(arm, np.asarray(theta, dtype=float), np.asarray(link),
                            np.asarray(offset, dtype=float), np.asarray(normal, dtype=float))


def tangents(arm: Arm, theta: np.ndarray, link: np.ndarray, offset: np.ndarray,
             normal: np.ndarray, side: float = 1.0) -> np.ndarray:
    """Unit tangents (K, 2) ``side * R90 g / |g|``; ``side = +1`` keeps the obstacle on the
    left of the motion in the (t1, t2) plane, ``-1`` on the right. Rows with ``g = 0`` (a
    contact at the shoulder) are zero."""
    g = cspace_normals(arm, theta, link, offset, normal)
    norm = np.linalg.norm(g, axis=-1, keepdims=True)
    return side * rot90(np.divide(g, norm, out=np.zeros_like(g), where=norm > 0))


def contact_types(arm: Arm, link: np.ndarray, offset: np.ndarray,
                  tol: float = 1e-9) -> np.ndarray:
    """The paper's contact type of each body point: ``'I'`` link 1, ``'elbow'``, ``'II'``
    link 2, ``'III'`` the tip."""
    link = np.asarray(link)
    offset = np.asarray(offset, dtype=float)
    out = np.where(link == 0, "I", "II").astype(object)
    out[((link == 0) & (offset >= arm.l1 - tol)) | ((link == 1) & (offset <= tol))] = "elbow"
    out[(link == 1) & (offset >= arm.l2 - tol)] = "III"
    return out


def tangent_type1(theta: np.ndarray) -> np.ndarray:
    """Type I (and elbow) tangent: pure ``t2`` motion, ``(0, 1)``."""
    return np.array([0.0, 1.0])


def tangent_type2(arm: Arm, theta: np.ndarray, l: float) -> np.ndarray:
    """Type II tangent vector ``(l, -(l + l1 cos t2))``: ``d t1 / d t2 = -l / (l + l1 cos t2)``
    for an obstacle pressing on link 2 at ``l`` from the elbow, normal to the link."""
    return np.array([l, -(l + arm.l1 * np.cos(theta[1]))])


def tangent_type3(arm: Arm, theta: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Type III tangent at the tip: ``adj(J_tip) R90 n`` (proportional to ``J^-1 n_perp``
    wherever ``J`` is invertible, and continuous through ``t2 = 0, pi``)."""
    jac = body_jacobians(arm, np.asarray(theta, dtype=float), np.array([1]),
                         np.array([arm.l2]))[0]
    return adjugate(jac) @ rot90(np.asarray(normal, dtype=float))
