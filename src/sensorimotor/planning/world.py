"""Polygonal obstacles in the arm's plane: validation, a JSON format and exact distances.

The distance routines are vectorised over all obstacle edges at once (no shapely in the
hot loop): point-to-edge distances for the skin and segment-to-edge distances for
collision checks.

JSON format (``World.load`` / ``World.save``)::

    {"obstacles": [{"vertices": [[x, y], ...], "reflectivity": 1.0, "name": "box"}, ...],
     "arm": {"link_lengths": [0.432, 0.432], "limits": [null, [-2.356, 2.356]]}}

``arm`` is optional; so are ``start`` and ``goal`` (joint angles in rad, read by
``sensorimotor plan`` when ``--start``/``--goal`` are not given) and the generator's
``stratum``, ``seed`` and ``info``. Coordinates in m, the shoulder at the origin unless
``arm.base``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.errors import InputError
from sensorimotor.planning.arm import Arm, link_segments

__all__ = ["Obstacle", "World", "arm_clearance", "point_edge_distances",
           "points_in_obstacles", "segment_edge_distances", "validate_polygon"]

_EPS = 1e-12


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _segments_cross(p0, p1, q0, q1) -> np.ndarray:
    """Whether segments p0p1 and q0q1 (broadcast shapes (..., 2)) intersect (touching counts)."""
    d1, d2 = p1 - p0, q1 - q0
    o1 = _cross(d1, q0 - p0)
    o2 = _cross(d1, q1 - p0)
    o3 = _cross(d2, p0 - q0)
    o4 = _cross(d2, p1 - q0)
    return (o1 * o2 <= 0) & (o3 * o4 <= 0) & ~((o1 == 0) & (o2 == 0) & (o3 == 0) & (o4 == 0))


def validate_polygon(vertices: Any, name: str = "vertices") -> np.ndarray:
    """Check a polygon and return its vertices (N, 2) in counter-clockwise order.

    Raises ValueError naming ``name`` for fewer than three vertices, non-finite values,
    repeated consecutive vertices, zero area or self-intersection.
    """
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not an array of numbers ({exc})") from None
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError(f"{name}: need at least three (x, y) vertices, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: vertices must be finite")
    if np.allclose(v[0], v[-1]) and len(v) > 3:
        v = v[:-1]  # a closed ring repeats its first vertex
    nxt = np.roll(v, -1, axis=0)
    edge_len = np.linalg.norm(nxt - v, axis=1)
    scale = max(float(np.ptp(v, axis=0).max()), _EPS)
    if np.any(edge_len <= 1e-9 * scale):
        raise ValueError(f"{name}: degenerate polygon (repeated consecutive vertex)")
    n = len(v)
    if n > 3:
        i, j = np.triu_indices(n, k=2)
        keep = ~((i == 0) & (j == n - 1))  # the closing edge touches edge 0
        i, j = i[keep], j[keep]
        hit = _segments_cross(v[i], nxt[i], v[j], nxt[j])
        if np.any(hit):
            k = int(np.argmax(hit))
            raise ValueError(f"{name}: self-intersecting polygon (edges {i[k]} and {j[k]} "
                             "cross)")
    # adjacent edges folding back onto each other
    prev = np.roll(v, 1, axis=0)
    a, b = v - prev, nxt - v
    fold = (np.abs(_cross(a, b)) <= 1e-12 * scale * scale) & (np.sum(a * b, axis=1) < 0)
    if np.any(fold):
        raise ValueError(f"{name}: self-intersecting polygon (an edge folds back at vertex "
                         f"{int(np.argmax(fold))})")
    area = 0.5 * float(np.sum(_cross(v, nxt)))
    if abs(area) <= 1e-9 * scale * scale:
        raise ValueError(f"{name}: degenerate polygon (zero area)")
    return v if area > 0 else v[::-1].copy()


@dataclass(frozen=True)
class Obstacle:
    """One simple polygon."""

    vertices: np.ndarray  # (N, 2) counter-clockwise corners, m
    reflectivity: float = 1.0  # infrared reflectivity in (0, 1], 1 = the sensor's reference
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", validate_polygon(
            self.vertices, f"obstacle {self.name or ''} vertices".replace("  ", " ")))
        r = float(self.reflectivity)
        if not (np.isfinite(r) and 0 < r <= 1):
            raise ValueError(f"reflectivity: need a value in (0, 1], got {self.reflectivity!r}")
        object.__setattr__(self, "reflectivity", r)


@dataclass(frozen=True)
class World:
    """Obstacles, with their edges stacked for vectorised distance queries."""

    obstacles: tuple[Obstacle, ...]
    arm: Arm | None = None  # the arm stored with the world file, if any

    def __post_init__(self) -> None:
        obstacles = tuple(self.obstacles)
        object.__setattr__(self, "obstacles", obstacles)
        if obstacles:
            a = np.concatenate([o.vertices for o in obstacles])
            b = np.concatenate([np.roll(o.vertices, -1, axis=0) for o in obstacles])
            owner = np.concatenate([np.full(len(o.vertices), i) for i, o in enumerate(obstacles)])
            refl = np.array([obstacles[i].reflectivity for i in owner])
        else:
            a = b = np.zeros((0, 2))
            owner = np.zeros(0, dtype=int)
            refl = np.zeros(0)
        object.__setattr__(self, "edge_a", a)
        object.__setattr__(self, "edge_b", b)
        object.__setattr__(self, "edge_owner", owner)
        object.__setattr__(self, "edge_reflectivity", refl)
        box = np.concatenate([np.minimum(a, b), np.maximum(a, b)], axis=1)
        object.__setattr__(self, "edge_box", box)  # (E, 4) xmin, ymin, xmax, ymax
        base = np.asarray(self.arm.base if self.arm is not None else (0.0, 0.0))
        if obstacles and points_in_obstacles(self, base[None])[0]:
            raise ValueError("obstacles: an obstacle covers the arm's shoulder")

    @property
    def n_edges(self) -> int:
        return len(self.edge_a)

    # --- file format -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"obstacles": [
            {"vertices": o.vertices.tolist(), "reflectivity": o.reflectivity,
             **({"name": o.name} if o.name else {})} for o in self.obstacles]}
        if self.arm is not None:
            out["arm"] = {"link_lengths": list(self.arm.link_lengths),
                          "limits": [list(v) if v is not None else None
                                     for v in self.arm.limits],
                          "base": list(self.arm.base)}
        return out

    @classmethod
    def from_dict(cls, data: Any, source: str = "world") -> World:
        """Build a world from the JSON structure; raise InputError naming ``source``."""
        if not isinstance(data, dict) or not isinstance(data.get("obstacles"), list):
            raise InputError(f"{source}: need an object with an 'obstacles' list")
        try:
            obstacles = []
            for i, entry in enumerate(data["obstacles"]):
                if not isinstance(entry, dict) or "vertices" not in entry:
                    raise ValueError(f"obstacle {i}: need an object with 'vertices'")
                try:
                    obstacles.append(Obstacle(np.asarray(entry["vertices"], dtype=float),
                                              float(entry.get("reflectivity", 1.0)),
                                              str(entry.get("name", ""))))
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"obstacle {i}: {exc}") from None
            arm = None
            if data.get("arm") is not None:
                spec = data["arm"]
                if not isinstance(spec, dict):
                    raise ValueError("arm: need an object")
                limits = spec.get("limits", [None, None])
                arm = Arm(tuple(spec.get("link_lengths", (0.432, 0.432))),
                          tuple(None if v is None else tuple(v) for v in limits),
                          tuple(spec.get("base", (0.0, 0.0))))
            return cls(tuple(obstacles), arm)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path: str | Path) -> World:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_dict(data, str(path))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")


def points_in_obstacles(world: World, points: np.ndarray) -> np.ndarray:
    """Whether each point (K, 2) lies inside (or on) any obstacle: bool (K,)."""
    p = np.asarray(points, dtype=float)
    if world.n_edges == 0:
        return np.zeros(len(p), dtype=bool)
    a, b = world.edge_a[None], world.edge_b[None]
    px, py = p[:, None, 0], p[:, None, 1]
    straddle = (a[..., 1] > py) != (b[..., 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[..., 0] + (py - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    flips = straddle & (px < x_cross)
    inside = np.zeros(len(p), dtype=bool)
    for i in range(len(world.obstacles)):
        mask = world.edge_owner == i
        inside |= (np.count_nonzero(flips[:, mask], axis=1) % 2) == 1
    return inside


def point_edge_distances(points: np.ndarray, a: np.ndarray,
                         b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K, E) from points (K, 2) to segments ``a``-``b`` (E, 2), and the closest
    points (K, E, 2)."""
    ab = b - a
    ap = points[:, None, :] - a[None]
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), _EPS)
    t = np.clip((ap[..., 0] * ab[:, 0] + ap[..., 1] * ab[:, 1]) / denom, 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    diff = points[:, None, :] - q
    return np.hypot(diff[..., 0], diff[..., 1]), q


def segment_edge_distances(p0: np.ndarray, p1: np.ndarray, a: np.ndarray,
                           b: np.ndarray) -> np.ndarray:
    """Distances (M, E) between segments ``p0``-``p1`` (M, 2) and edges ``a``-``b`` (E, 2);
    0 where they intersect."""
    d = np.minimum(point_edge_distances(p0, a, b)[0], point_edge_distances(p1, a, b)[0])
    d = np.minimum(d, point_edge_distances(a, p0, p1)[0].T)
    d = np.minimum(d, point_edge_distances(b, p0, p1)[0].T)
    hit = _segments_cross(p0[:, None], p1[:, None], a[None], b[None])
    return np.where(hit, 0.0, d)


def arm_clearance(world: World, arm: Arm, thetas: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Exact clearance (N,) of the arm (both links as segments) at configurations (N, 2).

    The clearance is the smallest distance between any arm point and any obstacle; it is
    0 where the arm touches or crosses an obstacle or lies inside one.
    """
    thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
    out = np.full(len(thetas), np.inf)
    if world.n_edges == 0:
        return out
    for s in range(0, len(thetas), chunk):
        base, elbow, tip = link_segments(arm, thetas[s:s + chunk])
        d1 = segment_edge_distances(base, elbow, world.edge_a, world.edge_b).min(axis=1)
        d2 = segment_edge_distances(elbow, tip, world.edge_a, world.edge_b).min(axis=1)
        d = np.minimum(d1, d2)
        inside = points_in_obstacles(world, tip) | points_in_obstacles(world, elbow)
        out[s:s + chunk] = np.where(inside, 0.0, d)
    return out
