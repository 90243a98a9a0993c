"""A configuration-space oracle for tests and benchmarks (never for the planner).

The arm's clearance ``c(theta)`` (its smallest distance to any obstacle, and to the joint
limits scaled by ``limit_scale``) is Lipschitz: no body point moves more than
``(l1 + l2) |d t1| + l2 |d t2|`` (:func:`~sensorimotor.planning.arm.motion_bound`). The
clearance at a cell's centre therefore bounds it over the whole cell, which certifies
cells as free (``c >= level`` everywhere) or colliding (``c < level`` everywhere). Cells
are refined from a coarse grid where neither holds.

A planner that keeps the nominal distance ``d0`` must reach T when S and T are connected
through cells certified free at ``d0 + margin``, and must call T unreachable when they are
disconnected even through cells possibly free at ``d0 - margin``; other instances are not
certified (a passage of width close to ``2 d0``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from sensorimotor.planning.arm import TWO_PI, Arm, motion_bound, wrap_angle
from sensorimotor.planning.world import World, arm_clearance

__all__ = ["CSpaceGrid", "OracleVerdict", "PathCheck", "bug2_bound", "check_path",
           "clearance_grid", "label_periodic", "oracle_verdict", "shortest_path"]


@dataclass(frozen=True)
class CSpaceGrid:
    """Certified bounds on the clearance over the cells of a regular (t1, t2) grid."""

    lower: np.ndarray  # (N1, N2) m, the clearance is at least this anywhere in the cell
    upper: np.ndarray  # (N1, N2) m, and at most this
    origin: np.ndarray  # (2,) rad, the corner of cell (0, 0)
    cell: np.ndarray  # (2,) rad, cell size per axis
    periodic: tuple[bool, bool]  # whether each axis wraps around
    evaluations: int  # clearance evaluations spent

    def __post_init__(self) -> None:
        if self.lower.shape != self.upper.shape or self.lower.ndim != 2:
            raise ValueError("lower and upper must be equal (N1, N2) arrays")

    @property
    def shape(self) -> tuple[int, int]:
        return self.lower.shape

    def index(self, theta: np.ndarray) -> tuple[int, int]:
        """The cell (i, j) holding configuration ``theta`` (2,)."""
        t = np.asarray(theta, dtype=float)
        t = np.where(self.periodic, wrap_angle(t), t)
        ij = np.floor((t - self.origin) / self.cell).astype(int)
        ij = np.clip(ij, 0, np.array(self.shape) - 1)
        return int(ij[0]), int(ij[1])

    def centers(self, axis: int) -> np.ndarray:
        return self.origin[axis] + (np.arange(self.shape[axis]) + 0.5) * self.cell[axis]

    @property
    def estimate(self) -> np.ndarray:
        """Mid-interval clearance (N1, N2), m."""
        return 0.5 * (self.lower + self.upper)


def _limit_distance(arm: Arm, thetas: np.ndarray, scale: float) -> np.ndarray:
    out = np.full(len(thetas), np.inf)
    for j, lim in enumerate(arm.limits):
        if lim is not None:
            out = np.minimum(out, scale * np.minimum(thetas[:, j] - lim[0], lim[1] - thetas[:, j]))
    return out


def clearance_grid(world: World, arm: Arm, *, resolution: int = 512, coarse: int = 64,
                   levels: tuple[float, float] = (0.02, 0.06),
                   limit_scale: float = 0.864) -> CSpaceGrid:
    """Certified clearance bounds on a ``resolution`` x ``resolution`` grid.

    Parameters
    ----------
    levels : (lo, hi), m
        Cells are refined until they are certified above ``hi`` or below ``lo`` (or the
        finest level is reached).
    limit_scale : m/rad
        Joint limits count as obstacles at ``limit_scale`` times the angle to the limit.
    """
    if resolution % coarse or (resolution // coarse) & (resolution // coarse - 1):
        raise ValueError("resolution: must be coarse times a power of two")
    lo_level, hi_level = levels
    origin = np.array([-np.pi if lim is None else lim[0] for lim in arm.limits])
    span = np.array([TWO_PI if lim is None else lim[1] - lim[0] for lim in arm.limits])
    lower = np.full((resolution, resolution), np.nan)
    upper = np.full((resolution, resolution), np.nan)
    n = coarse
    todo = np.ones((n, n), dtype=bool)
    evaluations = 0
    lip_wall = limit_scale * max(0.0 if arm.limits[0] is None else 1.0,
                                 0.0 if arm.limits[1] is None else 1.0)
    while True:
        cell = span / n
        ii, jj = np.nonzero(todo)
        thetas = origin + (np.stack([ii, jj], axis=1) + 0.5) * cell
        c = np.minimum(arm_clearance(world, arm, thetas), _limit_distance(arm, thetas,
                                                                          limit_scale))
        evaluations += len(thetas)
        half = 0.5 * cell
        delta = max(float(motion_bound(arm, half)), lip_wall * float(half.max()) * 2)
        b = resolution // n
        lo4 = lower.reshape(n, b, n, b)
        up4 = upper.reshape(n, b, n, b)
        lo4[ii, :, jj, :] = (c - delta)[:, None, None]
        up4[ii, :, jj, :] = (c + delta)[:, None, None]
        if n == resolution:
            break
        undecided = np.zeros((n, n), dtype=bool)
        undecided[ii, jj] = (c - delta < hi_level) & (c + delta >= lo_level)
        todo = np.repeat(np.repeat(undecided, 2, axis=0), 2, axis=1)
        n *= 2
    lower = np.maximum(lower, 0.0)
    return CSpaceGrid(lower, upper, origin, span / resolution,
                      (arm.limits[0] is None, arm.limits[1] is None), evaluations)


def label_periodic(mask: np.ndarray, periodic: tuple[bool, bool],
                   eight: bool = False) -> np.ndarray:
    """Connected components (N1, N2) int of ``mask``, merged across periodic edges."""
    structure = np.ones((3, 3), dtype=bool) if eight else None
    labels, count = ndimage.label(mask, structure=structure)
    if count == 0:
        return labels
    parent = np.arange(count + 1)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    pairs = []
    for axis in (0, 1):
        if not periodic[axis]:
            continue
        first = np.take(labels, 0, axis=axis)
        last = np.take(labels, -1, axis=axis)
        shifts = (-1, 0, 1) if eight else (0,)
        for s in shifts:
            pairs.append((first, np.roll(last, s)))
    if periodic[0] and periodic[1] and eight:
        pairs.append((np.array([labels[0, 0]]), np.array([labels[-1, -1]])))
        pairs.append((np.array([labels[0, -1]]), np.array([labels[-1, 0]])))
    for a, b in pairs:
        ok = (a > 0) & (b > 0)
        for x, y in set(zip(a[ok].tolist(), b[ok].tolist(), strict=True)):
            rx, ry = find(x), find(y)
            if rx != ry:
                parent[max(rx, ry)] = min(rx, ry)
    roots = np.array([find(i) for i in range(count + 1)])
    return roots[labels]


@dataclass(frozen=True)
class OracleVerdict:
    """What the grid certifies about one start/goal pair."""

    verdict: str  # "reachable", "unreachable" or "uncertified"
    reason: str

    @property
    def certified(self) -> bool:
        return self.verdict != "uncertified"


def oracle_verdict(grid: CSpaceGrid, start: np.ndarray, goal: np.ndarray, *,
                   levels: tuple[float, float] = (0.02, 0.06)) -> OracleVerdict:
    """Reachability of ``goal`` from ``start`` for a planner keeping a distance between
    ``levels[0]`` and ``levels[1]`` from obstacles."""
    lo_level, hi_level = levels
    s, t = grid.index(start), grid.index(goal)
    free = grid.lower >= hi_level
    lab = label_periodic(free, grid.periodic)
    if lab[s] and lab[s] == lab[t]:
        return OracleVerdict("reachable", f"connected through cells certified free at "
                             f"{hi_level:.3f} m clearance")
    maybe = grid.upper >= lo_level
    lab = label_periodic(maybe, grid.periodic, eight=True)
    if lab[s] != lab[t] or not lab[s]:
        return OracleVerdict("unreachable", f"disconnected even through cells possibly free at "
                             f"{lo_level:.3f} m clearance")
    return OracleVerdict("uncertified", "connected only through cells of clearance between "
                         f"{lo_level:.3f} and {hi_level:.3f} m")


_MOVES = ((1, 0, ()), (0, 1, ()), (1, 1, ((1, 0), (0, 1))), (1, -1, ((1, 0), (0, -1))),
          (1, 2, ((0, 1), (1, 1))), (2, 1, ((1, 0), (1, 1))), (1, -2, ((0, -1), (1, -1))),
          (2, -1, ((1, 0), (1, -1))))


def shortest_path(grid: CSpaceGrid, start: np.ndarray, goal: np.ndarray, *, level: float = 0.04,
                  resolution: int = 256) -> tuple[float, np.ndarray | None]:
    """Shortest path (rad) from ``start`` to ``goal`` through cells whose clearance
    estimate is at least ``level``: Dijkstra on a 16-neighbour grid (a knight's move needs
    the two cells it passes free). Returns ``(length, path (P, 2) in the covering plane)``,
    ``(inf, None)`` where there is none."""
    f = grid.shape[0] // resolution
    est = grid.estimate.reshape(resolution, f, resolution, f).min(axis=(1, 3))
    free = est >= level
    cell = grid.cell * f
    n1, n2 = free.shape
    idx = np.arange(n1 * n2).reshape(n1, n2)
    rows, cols, weights = [], [], []
    for di, dj, via in _MOVES:
        ok = free.copy()
        shifted_ok = np.roll(free, (-di, -dj), axis=(0, 1))
        ok &= shifted_ok
        for vi, vj in via:
            ok &= np.roll(free, (-vi, -vj), axis=(0, 1))
        if not grid.periodic[0]:
            ok[n1 - max(di, 0):, :] = False if di > 0 else ok[n1 - max(di, 0):, :]
        if not grid.periodic[1]:
            if dj > 0:
                ok[:, n2 - dj:] = False
            elif dj < 0:
                ok[:, :-dj] = False
        src = idx[ok]
        dst = np.roll(idx, (-di, -dj), axis=(0, 1))[ok]
        rows.append(src)
        cols.append(dst)
        weights.append(np.full(len(src), np.hypot(di * cell[0], dj * cell[1])))
    graph = sparse.csr_matrix((np.concatenate(weights), (np.concatenate(rows),
                                                          np.concatenate(cols))),
                              shape=(n1 * n2, n1 * n2))
    coarse_grid = CSpaceGrid(est, est, grid.origin, cell, grid.periodic, 0)
    s, t = coarse_grid.index(start), coarse_grid.index(goal)
    if not (free[s] and free[t]):
        return np.inf, None
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=idx[s],
                                  return_predecessors=True)
    if not np.isfinite(dist[idx[t]]):
        return np.inf, None
    chain = [idx[t]]
    while chain[-1] != idx[s]:
        chain.append(pred[chain[-1]])
    ij = np.array(np.unravel_index(np.array(chain[::-1]), (n1, n2))).T
    pts = grid.origin + (ij + 0.5) * cell
    # unwrap across periodic edges so the path is continuous
    steps = np.diff(pts, axis=0)
    for j in range(2):
        if grid.periodic[j]:
            steps[:, j] = wrap_angle(steps[:, j])
    pts = np.concatenate([pts[:1], pts[0] + np.cumsum(steps, axis=0)])
    start_c = pts[0] + (np.where(grid.periodic, wrap_angle(start - pts[0]), start - pts[0]))
    goal_c = pts[-1] + (np.where(grid.periodic, wrap_angle(goal - pts[-1]), goal - pts[-1]))
    pts = np.concatenate([start_c[None], pts, goal_c[None]])
    pts = _shortcut(grid, pts, level)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()), pts


def _shortcut(grid: CSpaceGrid, pts: np.ndarray, level: float) -> np.ndarray:
    """Greedy string pulling: drop waypoints while the straight segment stays in cells
    whose clearance estimate is at least ``level`` (removes the grid's 16-direction bias)."""
    free = grid.estimate >= level
    step = 0.5 * float(grid.cell.min())

    def visible(p: np.ndarray, q: np.ndarray) -> bool:
        n = max(int(np.ceil(np.linalg.norm(q - p) / step)), 1)
        x = p + np.linspace(0, 1, n + 1)[:, None] * (q - p)
        x = np.where(grid.periodic, wrap_angle(x), x)
        ij = np.floor((x - grid.origin) / grid.cell).astype(int)
        ij = np.clip(ij, 0, np.array(grid.shape) - 1)
        return bool(free[ij[:, 0], ij[:, 1]].all())

    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = i + 1
        while j + 1 < len(pts) and visible(pts[i], pts[j + 1]):
            j += 1
        out.append(pts[j])
        i = j
    return np.array(out)


def bug2_bound(grid: CSpaceGrid, start: np.ndarray, target: np.ndarray,
               level: float = 0.04) -> dict:
    """Bug2's bound ``D + 1/2 sum_i n_i p_i`` on the path along the M-line from ``start`` to
    ``target`` (covering-plane coordinates): ``D`` its length, ``n_i`` how often it enters
    the image of obstacle ``i`` (clearance below ``level``), ``p_i`` that image's perimeter
    (grid boundary length times pi/4, the mean ratio of a staircase to a curve)."""
    blocked = grid.estimate < level
    lab = label_periodic(blocked, grid.periodic, eight=True)
    start = np.asarray(start, dtype=float)
    target = np.asarray(target, dtype=float)
    length = float(np.linalg.norm(target - start))
    k = max(int(np.ceil(length / (0.25 * grid.cell.min()))), 2)
    samples = start + np.linspace(0, 1, k)[:, None] * (target - start)
    cells = np.array([grid.index(p) for p in samples])
    along = lab[cells[:, 0], cells[:, 1]]
    entries: dict[int, int] = {}
    for prev, cur in itertools.pairwise(along):
        if cur and cur != prev:
            entries[int(cur)] = entries.get(int(cur), 0) + 1
    if along[0]:
        entries[int(along[0])] = entries.get(int(along[0]), 0) + 1
    total = 0.0
    for comp, count in entries.items():
        m = lab == comp
        edges1 = np.count_nonzero(m != np.roll(m, 1, axis=0)) if grid.periodic[0] else \
            np.count_nonzero(np.diff(m, axis=0))
        edges2 = np.count_nonzero(m != np.roll(m, 1, axis=1)) if grid.periodic[1] else \
            np.count_nonzero(np.diff(m, axis=1))
        perimeter = (edges1 * grid.cell[1] + edges2 * grid.cell[0]) * np.pi / 4
        total += count * perimeter
    return {"D": length, "bound": length + 0.5 * total,
            "crossings": int(sum(entries.values()))}


@dataclass(frozen=True)
class PathCheck:
    """Exact collision check of an executed path, including between its steps."""

    collision: bool  # some configuration on the path (or between steps) touches an obstacle
    min_clearance: float  # m, smallest exact clearance at the path's configurations
    min_bound: float  # m, certified lower bound on the clearance along the whole path
    uncertain: int  # steps neither certified free nor shown to collide (0 when exact)
    first_collision: int  # index of the first colliding step, -1 if none


def check_path(world: World, arm: Arm, path: np.ndarray, max_depth: int = 16) -> PathCheck:
    """Check a path (N, 2) of configurations joined by straight joint-space steps.

    A step from ``a`` to ``b`` is certified free when ``c(a) + c(b) > L(b - a)`` (the
    clearance cannot reach 0 in between, ``L`` the arm's motion bound); otherwise it is
    bisected, up to ``max_depth`` times, until certified or a configuration with zero
    clearance is found.
    """
    path = np.atleast_2d(np.asarray(path, dtype=float))
    c = arm_clearance(world, arm, path)
    if np.all(np.isinf(c)):
        return PathCheck(False, np.inf, np.inf, 0, -1)
    colliding = np.flatnonzero(c <= 0)
    first = int(colliding[0]) if len(colliding) else -1
    a, b = path[:-1], path[1:]
    ca, cb = c[:-1], c[1:]
    owner = np.arange(len(a))
    min_bound = float(c.min())
    uncertain = 0
    bad: list[int] = []
    for _ in range(max_depth + 1):
        if len(a) == 0:
            break
        reach = motion_bound(arm, b - a)
        ok = ca + cb > reach
        if np.any(ok):
            min_bound = min(min_bound, float(((ca + cb - reach)[ok] / 2).min()))
        a, b, ca, cb, owner = a[~ok], b[~ok], ca[~ok], cb[~ok], owner[~ok]
        if len(a) == 0:
            break
        mid = 0.5 * (a + b)
        cm = arm_clearance(world, arm, mid)
        hit = cm <= 0
        bad.extend(owner[hit].tolist())
        keep = ~hit
        a, b, ca, cb, owner, mid, cm = (a[keep], b[keep], ca[keep], cb[keep], owner[keep],
                                        mid[keep], cm[keep])
        a = np.concatenate([a, mid])
        b = np.concatenate([mid, b])
        ca, cb = np.concatenate([ca, cm]), np.concatenate([cm, cb])
        owner = np.concatenate([owner, owner])
    else:
        uncertain = len(np.unique(owner))
    if bad:
        min_bound = 0.0
        first = min(bad) if first < 0 else min(first, min(bad))
    return PathCheck(first >= 0, float(c.min()), min_bound, uncertain, first)
