"""Several contacts at once, distance keeping and the rule for a pocket with no free tangent.

Cheung and Lumelsky (1988, section IV): every sensing pair that sees an obstacle gives a
local tangent; the arm follows the one that moves away from (or keeps its distance to)
every other contact in the prescribed local direction, and distance keeping turns that
tangent slightly towards or away from its obstacle to hold the nominal distance.

In a pocket narrower than twice the nominal distance both walls are closer than nominal.
With two contacts one of the two tangents always moves away from the other contact (the
rates ``g_B . t_A`` and ``g_A . t_B`` are ``+-cross(g_A, g_B)``): that is the way back out
of the pocket's mouth, so the arm turns back as if the pocket were solid. Where no
tangent is free at all (three or more contacts boxing the arm in) it takes the
least-approaching tangent without turning towards any obstacle, and :func:`keep_clear`
removes whatever would still approach a contact closer than nominal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FollowChoice", "follow_direction", "keep_clear"]

_SAME_CONTACT_COS = np.cos(np.deg2rad(25.0))  # normals this close belong to one contact


@dataclass(frozen=True)
class FollowChoice:
    """The direction chosen for one boundary-following step."""

    direction: np.ndarray  # (2,) unit vector in (t1, t2)
    contact: int  # index of the contact whose tangent was followed
    free: bool  # False where no tangent was free (the pocket rule)
    normal: np.ndarray  # (2,) unit configuration-space normal of that contact


def follow_direction(normals: np.ndarray, distances: np.ndarray, side: float, nominal: float,
                     gain: float, tolerance: float, max_turn: float = 0.7,
                     previous: np.ndarray | None = None,
                     unit_normals: np.ndarray | None = None) -> FollowChoice:
    """Choose the direction of one boundary-following step.

    Parameters
    ----------
    normals : ndarray of shape (A, 2)
        Configuration-space normals ``J^T n`` of the active contacts (non-zero rows).
    distances : ndarray of shape (A,)
        Their sensed distances, m.
    side : +1 or -1
        Local direction: the obstacle on the left (+1) or right (-1) in the (t1, t2) plane.
    nominal : float
        Distance to keep, m.
    gain : float
        Distance keeping: the tangent turns by ``gain (nominal - d) / nominal`` rad
        (clipped to ``max_turn``) away from the obstacle.
    tolerance : float
        A tangent is free if it approaches no other contact faster than this (cosine).
    previous : ndarray of shape (2,), optional
        Unit normal of the contact followed at the previous step. Where no contact is
        within the nominal distance (the arm has drifted off the boundary, e.g. round a
        convex corner) the arm keeps to that surface rather than turn to another obstacle
        that merely happens to be nearer.
    unit_normals : ndarray of shape (A, 2), optional
        ``normals`` already divided by their lengths (the caller's, to save the work).

    A contact within the nominal distance is a constraint; among the free tangents of the
    constraints the nearest contact's is followed.
    """
    if unit_normals is None:
        g = normals / np.sqrt((normals * normals).sum(axis=1))[:, None]
    else:
        g = unit_normals
    t = np.empty_like(g)  # side * R90 g
    np.multiply(g[:, 1], -side, out=t[:, 0])
    np.multiply(g[:, 0], side, out=t[:, 1])
    if len(g) == 1:
        worst = np.full(1, np.inf)
    else:
        approach = g @ t.T  # [j, k]: rate at which tangent k changes contact j's distance
        # constraints: other contacts (not one seen twice) already at the nominal distance
        other = ((g @ g.T) < _SAME_CONTACT_COS) & (distances <= nominal)[:, None]
        worst = np.where(other, approach, np.inf).min(axis=0)  # (A,)
    free = worst >= -tolerance
    close = distances <= nominal
    free_close = free & close
    if free_close.any():
        k = int(np.argmin(np.where(free_close, distances, np.inf)))
        turn = min(max(gain * (nominal - distances[k]) / nominal, -max_turn), max_turn)
        is_free = True
    elif free.any():
        if previous is not None and not close.any():
            k = int(np.argmax(np.where(free, g @ previous, -np.inf)))
        else:
            k = int(np.argmin(np.where(free, distances, np.inf)))
        turn = min(max(gain * (nominal - distances[k]) / nominal, -max_turn), max_turn)
        is_free = True
    else:
        k = int(np.argmax(worst))
        turn = min(max(gain * (nominal - distances[k]) / nominal, 0.0), max_turn)
        is_free = False
    v = math.cos(turn) * t[k] + math.sin(turn) * g[k]
    v = keep_clear(v, g, distances, nominal)
    return FollowChoice(v, k, bool(is_free), g[k])


def keep_clear(v: np.ndarray, g: np.ndarray, distances: np.ndarray, nominal: float) -> np.ndarray:
    """Remove from ``v`` (2,) any component that approaches a contact already closer than
    ``nominal`` (unit normals ``g`` (A, 2)); fall back to backing away along their mean
    normal where nothing is left."""
    close = distances < nominal
    n_close = int(np.count_nonzero(close))
    if n_close == 0:
        return v
    out = v
    if n_close == 1:
        j = int(close.argmax())
        rate = float(g[j].dot(out))
        if rate < 0:
            out = out - rate * g[j]
        g_close = g[j:j + 1]
    else:
        for j in np.flatnonzero(close)[np.argsort(distances[close])]:
            rate = float(g[j].dot(out))
            if rate < 0:
                out = out - rate * g[j]
        g_close = g[close]
    if (g_close @ out).min() < -1e-9 or math.sqrt(out.dot(out)) < 1e-6:
        out = g_close.sum(axis=0)
        if math.sqrt(out.dot(out)) < 1e-9:
            out = g[np.argmin(distances)]
    return out / math.sqrt(out.dot(out))
