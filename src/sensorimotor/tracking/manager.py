"""Several dart trajectories at once: gating, association, confirmation and deletion.

Linderoth et al. (Sec. 4.4) keep one filter per trajectory so that one false measurement
cannot block the tracker: measurements that match no trajectory start a new one, and
trajectories without measurements for a while are dropped. This layer does that with the
standard multi-target parts (Blackman and Popoli, "Design and Analysis of Modern Tracking
Systems", 1999, ch. 6-7):

* per camera, the NIS of every detection against every trajectory's predicted pixel,
  gated at a chi-square threshold, and global nearest-neighbour association
  (:func:`scipy.optimize.linear_sum_assignment`);
* the associated detections of all cameras update the trajectory with one of three
  measurement models (``"triangulate"``, ``"planes"``, ``"pinhole"``), gated again on
  the NIS of the joint update;
* detections left over start tentative trajectories (triangulated from pairs of
  cameras, or along the viewline at a prior depth with one camera), confirmed after M
  hits in N frames and deleted after missed frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from sensorimotor.tracking import kalman
from sensorimotor.tracking.impact import Board, Impact, NoImpact, predict_impact
from sensorimotor.tracking.orientation import axis_from_views

__all__ = ["METHODS", "CameraObservation", "ManagerOptions", "StepResult", "Track",
           "TrackReport", "TrajectoryManager"]

METHODS = ("triangulate", "planes", "pinhole")


@dataclass(frozen=True)
class ManagerOptions:
    """Options of the trajectory layer."""

    method: str = "planes"  # measurement model: "triangulate", "planes" or "pinhole"
    instrumental_planes: bool = False  # plane rows through the predicted bearing, not the
    # measured one: unbiased with a single camera (see kalman.plane_rows)
    confirm_hits: int = 3  # M: updates needed ...
    confirm_window: int = 4  # N: ... within this many frames to confirm a trajectory
    max_misses: int = 6  # a confirmed trajectory is deleted after this many misses in a row
    tentative_max_misses: int = 1  # a tentative one after this many
    max_tracks: int = 16  # most trajectories kept at once
    min_speed: float = 2.0  # slower confirmed trajectories are not reported [m/s]
    orientation: bool = False  # correct the tail point to the centre of mass
    tail_to_centre_m: float = 0.0725  # distance from the tracked tail point to the CoM [m]
    max_axis_angle: float = 0.5  # measured axes farther than this from the flight are unused
    init_depth_m: float = 2.0  # one camera: prior depth of a new trajectory [m]
    init_depth_sigma_m: float = 1.0  # one camera: its standard deviation [m]
    horizon_s: float = 2.0  # hits later than this are not predicted [s]
    min_separation_m: float = 0.12  # no new trajectory this close to an existing one [m]
    lateral_separation_m: float = 0.05  # ... unless this far beside its flight line: a
    # second view of one dart lies along it (flights, barrel), another dart may lie beside [m]
    body_length_m: float = 0.15  # a left-over detection on the image of a dart a confirmed
    body_halfwidth_m: float = 0.03  # trajectory took - the segment this long either side of
    # the taken detection along the flight, this wide - is another part of that dart
    # (flights, barrel) and starts no trajectory [m]
    body_min_speed: float = 4.0  # ... if that trajectory flies at least this fast [m/s]
    edge_margin_px: float = 8.0  # a dart this near an image edge may be missed unseen [px]
    past_board_m: float = 0.05  # a trajectory this far behind the board plane is deleted [m]
    coast_min_updates: int = 15  # trajectories with this many updates coast out of view ...
    coast_s: float = 0.25  # ... for at most this long after their last update [s]
    pair_window_s: float = 0.006  # unsynchronised cameras: pair detections this far apart [s]
    unresolved_px: float = 12.0  # two trajectories predicted this close in a view with one
    # detection between them take nothing from it (the darts overlap there: one blob) [px]
    keep_history: bool = False  # store every posterior (for smoothing and plots)
    static_sightings: int = 5  # a detection seen this often on one pixel is a static
    # dart-coloured object in that view and is dropped from then on (0: never)
    static_radius_px: float = 1.5  # ... within this of the pixel [px]
    static_gap_s: float = 0.1  # ... with sightings at most this far apart [s]

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method: expected one of {METHODS}, got {self.method!r}")
        if not 1 <= self.confirm_hits <= self.confirm_window:
            raise ValueError(f"confirm_hits: expected 1..confirm_window, "
                             f"got {self.confirm_hits} of {self.confirm_window}")
        if self.max_misses < 0 or self.tentative_max_misses < 0:
            raise ValueError("max_misses, tentative_max_misses: expected >= 0")
        if self.max_tracks < 1:
            raise ValueError(f"max_tracks: expected >= 1, got {self.max_tracks}")
        if not self.init_depth_m > 0 or not self.init_depth_sigma_m > 0:
            raise ValueError("init_depth_m, init_depth_sigma_m: expected > 0")
        if self.static_sightings < 0 or not self.static_radius_px > 0 \
                or not self.static_gap_s > 0:
            raise ValueError("static_sightings, static_radius_px, static_gap_s: expected "
                             ">= 0, > 0 and > 0")


class _StaticPixels:
    """One view's static dart-coloured objects, learned from the detections.

    A dart in flight moves several pixels a frame in every view (the cameras stand beside
    the board, not on its line of flight); a detection that stays within ``radius_px`` of
    one pixel for ``sightings`` sightings, each within ``gap_s`` of the last, is an object
    lying still (or a dart not yet thrown, or one already in the board) and is dropped
    from then on. Such objects otherwise keep trajectories of their own, whose gates grow
    as the ballistic model fails to fit them, and pair with a dart's detection in the
    other view into ghosts.
    """

    def __init__(self, sightings: int, radius_px: float, gap_s: float) -> None:
        self.sightings, self.r2, self.gap_s = sightings, radius_px ** 2, gap_s
        self.static: list[tuple[float, float]] = []  # pixels of known static objects
        # pixels seen recently, not yet static: [u, v, sightings, last sighting (s)]
        self._cand: list[list[float]] = []

    def keep(self, uv: NDArray[np.float64], t: float) -> NDArray[np.bool_]:
        """Learn from this frame's detections ``uv`` (K, 2); True where one is not static.

        Plain Python lists: a view holds one or a few detections and a few dozen recent
        pixels, where each NumPy call would cost more than the loop."""
        keep = np.ones(uv.shape[0], dtype=bool)
        if not self.sightings or not uv.shape[0]:
            return keep
        r2 = self.r2
        cand = [c for c in self._cand if t - c[3] <= self.gap_s]
        fresh = []
        for k, (u, v) in enumerate(uv.tolist()):
            if any((u - a) ** 2 + (v - b) ** 2 <= r2 for a, b in self.static):
                keep[k] = False
                continue
            best, j = r2, -1
            for i, c in enumerate(cand):
                d2 = (u - c[0]) ** 2 + (v - c[1]) ** 2
                if d2 <= best and c[3] != t:
                    best, j = d2, i
            if j < 0:
                fresh.append([u, v, 1, t])
                continue
            c = cand[j]
            c[2] += 1
            c[3] = t
            if c[2] >= self.sightings:
                self.static.append((c[0], c[1]))
        self._cand = [c for c in cand if c[2] < self.sightings] + fresh
        return keep


@dataclass(frozen=True)
class CameraObservation:
    """What one camera saw at one instant.

    Attributes
    ----------
    uv : ndarray of shape (K, 2)
        Detected dart positions (distorted pixels, column/row); K may be 0.
    axis_uv : ndarray of shape (K, 2), optional
        Unit image direction of each dart's axis (NaN where unknown).
    """

    uv: NDArray[np.float64]
    axis_uv: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        uv = np.asarray(self.uv, dtype=np.float64).reshape(-1, 2)
        object.__setattr__(self, "uv", uv)
        if self.axis_uv is not None:
            ax = np.asarray(self.axis_uv, dtype=np.float64).reshape(-1, 2)
            if ax.shape != uv.shape:
                raise ValueError(f"axis_uv: expected shape {uv.shape}, got {ax.shape}")
            object.__setattr__(self, "axis_uv", ax)


@dataclass
class Track:
    """One trajectory's persistent state (mutable; owned by the manager)."""

    id: int
    x: NDArray[np.float64]
    P: NDArray[np.float64]
    t: float
    born: float
    hits: list[bool] = field(default_factory=list)  # last confirm_window frames
    updates: int = 1
    misses: int = 0
    last_update: float = float("-inf")
    confirmed: bool = False
    history: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]] = field(
        default_factory=list)
    together: dict[int, int] = field(default_factory=dict)  # other id: steps both updated


@dataclass(frozen=True)
class TrackReport:
    """A trajectory after one step."""

    id: int
    confirmed: bool
    x: NDArray[np.float64]  # (6,) state at the step's time
    P: NDArray[np.float64]  # (6, 6)
    updated: bool  # whether a measurement updated it in this step
    updates: int  # measurements used so far
    impact: Impact | NoImpact


@dataclass(frozen=True)
class StepResult:
    """All trajectories after one step, and what happened to the measurements."""

    t: float
    tracks: tuple[TrackReport, ...]
    rejected: int  # associated measurements rejected by the update gate
    used: int  # measurements used by updates
    spawned: int  # new trajectories started
    skipped: str = ""  # non-empty: the step was skipped, and why

    @property
    def primary(self) -> TrackReport | None:
        """The reported trajectory: confirmed, fast enough, with a hit; hits on the board
        first, then the most measurements."""
        good = [tr for tr in self.tracks if tr.confirmed and tr.impact]
        if not good:
            return None
        return max(good, key=lambda tr: (tr.impact.on_board, tr.updates, -tr.id))


class TrajectoryManager:
    """Keeps one Kalman filter per dart trajectory (a ``step()`` automaton).

    Parameters
    ----------
    rig : sensorimotor.camera.CameraRig
    board : Board
    filter_options : kalman.FilterOptions
    options : ManagerOptions
    """

    def __init__(self, rig, board: Board, filter_options: kalman.FilterOptions | None = None,
                 options: ManagerOptions | None = None) -> None:
        filter_options = filter_options or kalman.FilterOptions()
        options = options or ManagerOptions()
        self.rig = rig
        self.board = board
        self.fopt = filter_options
        self.options = options
        self.geom = kalman.camera_geometry(rig)
        self.g = filter_options.g
        self.tracks: list[Track] = []
        self.t: float | None = None
        self._next_id = 0
        self._gate2 = kalman.gate_threshold(2, filter_options.gate_probability)
        self._gate_v = kalman.gate_threshold(3, filter_options.gate_probability)
        self.deleted: list[Track] = []
        self._recent: dict[int, tuple[float, NDArray[np.float64]]] = {}
        self._static = [_StaticPixels(options.static_sightings, options.static_radius_px,
                                      options.static_gap_s) for _ in self.geom]

    # -- helpers ----------------------------------------------------------------------
    def _normalize(self, i: int, uv: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.rig.cameras[i].normalize(uv)

    def predicted_pixels(self, track: Track, i: int
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted undistorted pixel (2,) of a track in camera ``i`` and its innovation
        covariance S (2, 2)."""
        cam = self.geom[i]
        res, H, R = kalman.pinhole_rows([cam], np.zeros((1, 2)), track.x,
                                        self.fopt.pixel_sigma_px,
                                        kalman.body_covariance(track.x, self.fopt),
                                        self.fopt.body_cap_px)
        S = H @ track.P @ H.T + R
        return -res, S

    def _spawn(self, t: float, point: NDArray[np.float64], cov: NDArray[np.float64]) -> None:
        x, P = kalman.initial_state(point, cov, self.fopt)
        tr = Track(id=self._next_id, x=x, P=P, t=t, born=t, hits=[True], last_update=t)
        if self.options.keep_history:
            tr.history.append((t, x.copy(), P.copy()))
        self._next_id += 1
        self.tracks.append(tr)

    # -- the automaton ----------------------------------------------------------------
    def step(self, t: float, observations: list[CameraObservation | None]) -> StepResult:
        """Predict every trajectory to ``t``, associate, update, confirm, delete, spawn.

        Parameters
        ----------
        t : float
            Timestamp [s]; a step at or before the previous one is skipped (reported).
        observations : list of CameraObservation or None
            One entry per rig camera; None where the camera delivered no frame.
        """
        opt = self.options
        if len(observations) != len(self.geom):
            raise ValueError(f"observations: expected {len(self.geom)} entries, "
                             f"got {len(observations)}")
        if not np.isfinite(t):
            return StepResult(float(t), self._reports(set()), 0, 0, 0,
                              skipped="timestamp is not finite")
        if self.t is not None and t <= self.t:
            why = "duplicate timestamp" if t == self.t else "timestamp out of order"
            return StepResult(float(t), self._reports(set()), 0, 0, 0, skipped=why)
        self.t = t
        # predict
        for tr in self.tracks:
            dt = t - tr.t
            tr.x, tr.P, _ = kalman.predict(tr.x, tr.P, dt, self.g, self.fopt.accel_noise,
                                           self.fopt.drag_per_m)
            tr.t = t
        # per-camera measurements in normalised / undistorted pixel coordinates
        xy: list[NDArray[np.float64] | None] = []
        axes: list[NDArray[np.float64] | None] = []
        for i, ob in enumerate(observations):
            if ob is None or ob.uv.shape[0] == 0:
                xy.append(None)
                axes.append(None)
                continue
            finite = np.all(np.isfinite(ob.uv), axis=1)
            finite[finite] = self._static[i].keep(ob.uv[finite], t)
            uv = ob.uv[finite]
            xy.append(self._normalize(i, uv) if uv.shape[0] else None)
            if ob.axis_uv is not None and uv.shape[0]:
                axes.append(self._normalize(i, uv + 5.0 * ob.axis_uv[finite]))
            else:
                axes.append(None)
        self._drop_static_tracks()
        # association: per camera gates, then the jointly best detections of all cameras
        assigned, free = self._associate(xy)
        # updates
        rejected = used = 0
        updated: set[int] = set()
        for tr in self.tracks:
            a = assigned[tr.id]
            if not a:
                continue
            cams = sorted(a)
            meas = np.array([xy[i][a[i]] for i in cams])
            if opt.orientation:
                meas = self._orientation_corrected(tr, cams, meas,
                                                   [None if axes[i] is None else axes[i][a[i]]
                                                    for i in cams])
            ok = self._update(tr, cams, meas)
            if ok:
                updated.add(tr.id)
                used += len(cams)
            else:
                rejected += len(cams)
                for i in cams:  # rejected measurements may start a trajectory
                    free[i][a[i]] = True
        # bookkeeping: confirmation and deletion
        keep = []
        for tr in self.tracks:
            hit = tr.id in updated
            if tr.born != t:
                tr.hits.append(hit)
                tr.hits = tr.hits[-opt.confirm_window:]
            if hit:
                tr.updates += 1
                tr.misses = 0
                tr.last_update = t
            elif tr.born != t:
                # a well-established dart out of every view coasts on towards the board
                coast = (tr.confirmed and tr.updates >= opt.coast_min_updates
                         and t - tr.last_update <= opt.coast_s and not self._visible(tr))
                if not coast:
                    tr.misses += 1
            if not tr.confirmed and sum(tr.hits) >= opt.confirm_hits:
                tr.confirmed = True
            limit = opt.max_misses if tr.confirmed else opt.tentative_max_misses
            too_old = (not tr.confirmed and len(tr.hits) >= opt.confirm_window)
            gone = self.board.signed_distance(tr.x[:3])[0] < -opt.past_board_m
            if tr.misses > limit or too_old or gone or not np.all(np.isfinite(tr.x)):
                self.deleted.append(tr)
                continue
            if opt.keep_history:
                tr.history.append((t, tr.x.copy(), tr.P.copy()))
            keep.append(tr)
        both = [tr for tr in keep if tr.confirmed and tr.id in updated]
        for tr in both:  # updated in one step by detections of their own: two darts
            for other in both:
                if other is not tr:
                    tr.together[other.id] = tr.together.get(other.id, 0) + 1
        self.tracks = self._drop_duplicates(keep)
        self._claim_bodies(xy, free, assigned, updated)
        # A trajectory slower than any dart in flight (a ghost pairing one camera's dart
        # with a static object in the other, or a dart still in the hand) does not keep its
        # detections from starting trajectories: otherwise the ghost takes the dart's
        # detection in one view every frame and the dart's own pair never forms. A new
        # trajectory at the slow one's own point is refused by the separation test (with
        # two or more cameras; one camera alone pairs nothing and has no such test).
        for tr in self.tracks if len(self.geom) > 1 else ():
            if tr.id in updated and float(np.linalg.norm(tr.x[3:])) < opt.min_speed:
                for i, k in assigned[tr.id].items():
                    free[i][k] = True
        # unsynchronised cameras: pair with another camera's recent left-over detections
        xy_sp, free_sp = list(xy), list(free)
        for i in range(len(xy)):
            if xy[i] is None and i in self._recent:
                t_old, m_old = self._recent[i]
                if t - t_old <= opt.pair_window_s:
                    xy_sp[i], free_sp[i] = m_old, np.ones(m_old.shape[0], dtype=bool)
        spawned = self._spawn_from(t, xy_sp, free_sp)
        for i, m in enumerate(xy):
            if m is not None:
                left = m[free[i]]
                if left.shape[0]:
                    self._recent[i] = (t, left)
                else:
                    self._recent.pop(i, None)
        return StepResult(float(t), self._reports(updated), rejected, used, spawned)

    def _associate(self, xy: list[NDArray[np.float64] | None]
                   ) -> tuple[dict[int, dict[int, int]], list[NDArray[np.bool_]]]:
        """Detections to trajectories: ``{track id: {camera: detection}}`` and the free masks.

        Each detection is first gated per camera on its 2-D NIS against the trajectory's
        predicted pixel. Then the assignment is chosen jointly over the cameras: a
        trajectory's cost is the NIS of its stacked measurement (all its cameras at once,
        with the cross-camera correlation its covariance implies) plus ``gate`` for each
        camera it takes nothing from, and the sum over trajectories is minimised with every
        detection used at most once (global nearest neighbour over camera tuples; Blackman
        and Popoli 1999, ch. 6). Two darts passing close by one another then keep their own
        detections: giving one trajectory dart A in one view and dart B in the other places
        it on neither, which the joint NIS sees and the per-camera costs do not. Two
        trajectories predicted within ``unresolved_px`` of each other in a view where their
        gates hold only one detection take nothing from it (one blob covers both darts
        there; the other views still update them). Where the
        choices are too many the per-camera assignment
        (:func:`scipy.optimize.linear_sum_assignment`) is used.
        """
        opt = self.options
        assigned: dict[int, dict[int, int]] = {tr.id: {} for tr in self.tracks}
        free = [np.ones(0 if m is None else m.shape[0], dtype=bool) for m in xy]
        cams_seen = [i for i, m in enumerate(xy) if m is not None]
        if not self.tracks or not cams_seen:
            return assigned, free
        m_out = opt.edge_margin_px
        upx = {i: xy[i] * self.geom[i].f + self.geom[i].c for i in cams_seen}
        G = [self.geom[i] for i in cams_seen]
        gate = self._gate2
        costs = {i: np.full((len(self.tracks), xy[i].shape[0]), np.inf) for i in cams_seen}
        preds, covs = [], []
        for r, tr in enumerate(self.tracks):
            res, H, R = kalman.pinhole_rows(G, np.zeros((len(G), 2)), tr.x,
                                            self.fopt.pixel_sigma_px,
                                            kalman.body_covariance(tr.x, self.fopt),
                                            self.fopt.body_cap_px)
            S = H.dot(tr.P).dot(H.T)
            S += R
            pred = -res.reshape(-1, 2)
            preds.append(pred)
            covs.append(S)
            for k, i in enumerate(cams_seen):
                cam = self.geom[i]
                if float(cam.R[2].dot(tr.x[:3])) + float(cam.t[2]) <= 1e-3:
                    continue
                u, v = pred[k]
                w, h = self.rig.cameras[i].image_size
                if tr.confirmed and not (-m_out <= u <= w + m_out and -m_out <= v <= h + m_out):
                    continue  # predicted out of this view: nothing here can be the dart
                costs[i][r] = _nis2(upx[i] - pred[k], S[2 * k:2 * k + 2, 2 * k:2 * k + 2])
        # darts overlapping in one view give one blob between them: that view is left out
        for k, i in enumerate(cams_seen):
            for r1 in range(len(self.tracks)):
                for r2 in range(r1 + 1, len(self.tracks)):
                    gap = np.linalg.norm(preds[r1][k] - preds[r2][k])
                    near = (costs[i][r1] <= gate) | (costs[i][r2] <= gate)
                    if gap < opt.unresolved_px and np.count_nonzero(near) < 2:
                        costs[i][r1] = np.inf
                        costs[i][r2] = np.inf
        # candidate camera tuples per trajectory, each with the NIS of its stacked measurement
        options_per_track = []
        n_combos = 1
        for r in range(len(self.tracks)):
            resid = [upx[i] - preds[r][k] for k, i in enumerate(cams_seen)]
            scored = _tuple_costs(covs[r], resid, [costs[i][r] for i in cams_seen], gate,
                                  limit=256)
            if scored is None:
                n_combos = np.inf
                break
            options_per_track.append(scored)
            n_combos *= len(scored)
        if n_combos <= 20000:  # every trajectory has its choices
            best: list[tuple[int, ...]] = []
            if len(options_per_track) == 1:  # one trajectory: its cheapest choice
                best = [options_per_track[0][0][1]]
            else:
                best_cost = np.inf
                used = [set() for _ in cams_seen]
                chosen: list[tuple[int, ...]] = []

                def search(r: int, acc: float) -> None:
                    nonlocal best_cost, best
                    if acc >= best_cost:
                        return
                    if r == len(options_per_track):
                        best_cost, best = acc, list(chosen)
                        return
                    for cost, tup in options_per_track[r]:
                        if any(c >= 0 and c in used[k] for k, c in enumerate(tup)):
                            continue
                        for k, c in enumerate(tup):
                            if c >= 0:
                                used[k].add(c)
                        chosen.append(tup)
                        search(r + 1, acc + cost)
                        chosen.pop()
                        for k, c in enumerate(tup):
                            if c >= 0:
                                used[k].discard(c)

                search(0, 0.0)
            for r, tup in enumerate(best):
                for k, c in enumerate(tup):
                    if c >= 0:
                        assigned[self.tracks[r].id][cams_seen[k]] = c
                        free[cams_seen[k]][c] = False
            return assigned, free
        for i in cams_seen:  # too many choices: camera by camera
            gated = np.where(costs[i] <= gate, costs[i], 1e12)
            rows, cols = linear_sum_assignment(gated)
            for r, c in zip(rows, cols, strict=True):
                if gated[r, c] < 1e12:
                    assigned[self.tracks[r].id][i] = int(c)
                    free[i][c] = False
        return assigned, free

    def _orientation_corrected(self, tr: Track, cams: list[int], meas: NDArray[np.float64],
                               second: list[NDArray[np.float64] | None]) -> NDArray[np.float64]:
        """Measurements with the wobble of the tail around the centre of mass removed.

        A dart flying straight has its tail at ``c - L v/|v|`` (centre of mass ``c``,
        tail-to-centre distance ``L``); a wobbling one at ``c - L a`` with its axis ``a``
        measured in two or more views (:func:`axis_from_views`). Moving the measured tail
        by ``L (a - v/|v|)`` gives the tail point of the straight-flying dart, a smooth
        ballistic path the filter can follow, without any jump where no axis is measured.
        Axes farther than ``max_axis_angle`` from the flight are not trusted.
        """
        opt = self.options
        speed = float(np.linalg.norm(tr.x[3:]))
        if (len(cams) < 2 or not tr.confirmed or speed <= opt.min_speed
                or not all(s is not None and np.all(np.isfinite(s)) for s in second)):
            return meas
        vhat = tr.x[3:] / speed
        G = [self.geom[i] for i in cams]
        ra = np.array([g.R.T @ np.array([m[0], m[1], 1.0]) for g, m in zip(G, meas,
                                                                          strict=True)])
        rb = np.array([g.R.T @ np.array([s[0], s[1], 1.0]) for g, s in zip(G, second,
                                                                          strict=True)])
        axis = axis_from_views(np.array([g.center for g in G]), ra, rb)
        if not np.all(np.isfinite(axis)):
            return meas
        axis = axis if axis @ vhat >= 0 else -axis
        if axis @ vhat < np.cos(opt.max_axis_angle):
            return meas
        point, _, _ = kalman.triangulate_rays(G, meas, self.fopt.pixel_sigma_px)
        if not np.all(np.isfinite(point)):
            return meas
        shift = opt.tail_to_centre_m * (axis - vhat)
        out = meas.copy()
        for k, g in enumerate(G):
            pa = g.R @ point + g.t
            pb = g.R @ (point + shift) + g.t
            if pa[2] <= 1e-3 or pb[2] <= 1e-3:
                return meas
            out[k] = meas[k] + (pb[:2] / pb[2] - pa[:2] / pa[2])
        return out

    def _update(self, tr: Track, cams: list[int], meas: NDArray[np.float64]) -> bool:
        G = [self.geom[i] for i in cams]
        sigma = self.fopt.pixel_sigma_px
        sm = kalman.body_covariance(tr.x, self.fopt)
        method = self.options.method
        if method == "triangulate":
            if len(cams) < 2:
                return False
            point, cov, gap = kalman.triangulate_rays(G, meas, sigma, sm)
            if not gap <= self.fopt.max_gap_m:
                return False
            res, H, R = kalman.point_rows(point, cov, tr.x)
        elif method == "planes":
            res, H, R = kalman.plane_rows(G, meas, tr.x, sigma, sm, self.fopt.body_cap_px,
                                          instrumental=self.options.instrumental_planes)
        else:
            upx = np.array([m * g.f + g.c for g, m in zip(G, meas, strict=True)])
            res, H, R = kalman.pinhole_rows(G, upx, tr.x, sigma, sm, self.fopt.body_cap_px)
        gate = kalman.gate_threshold(res.shape[0], self.fopt.gate_probability)
        up = kalman.update(tr.x, tr.P, res, H, R, gate)
        if up.accepted:
            tr.x, tr.P = up.x, up.P
        return up.accepted

    def _drop_static_tracks(self) -> None:
        """Delete slow confirmed trajectories predicted on a static object's pixel in some
        view: a static object's own trajectory, or a ghost pairing it with a dart seen in
        another view. Once the object's detections are dropped (:class:`_StaticPixels`),
        such a trajectory would take whatever else its wide gate holds."""
        r2 = (2.0 * self.options.static_radius_px) ** 2
        keep = []
        for tr in self.tracks:
            if tr.confirmed and math.hypot(*tr.x[3:]) < self.options.min_speed:
                on_static = False
                for i, sp in enumerate(self._static):
                    if sp.static:
                        u, v = self.rig.project(i, tr.x[None, :3])[0].tolist()
                        if any((u - a) ** 2 + (v - b) ** 2 <= r2 for a, b in sp.static):
                            on_static = True
                            break
                if on_static:
                    self.deleted.append(tr)
                    continue
            keep.append(tr)
        self.tracks = keep

    def _spawn_from(self, t: float, xy: list[NDArray[np.float64] | None],
                    free: list[NDArray[np.bool_]]) -> int:
        opt = self.options
        n0 = len(self.tracks)
        cams = [i for i, m in enumerate(xy) if m is not None and free[i].any()]
        sigma = self.fopt.pixel_sigma_px
        if len(self.geom) == 1:
            if cams:
                g = self.geom[0]
                for k in np.nonzero(free[0])[0]:
                    if len(self.tracks) >= opt.max_tracks:
                        break
                    m = xy[0][k]
                    d = g.R.T @ np.array([m[0], m[1], 1.0])
                    d /= np.linalg.norm(d)
                    point = g.center + opt.init_depth_m * d
                    s_lat = opt.init_depth_m * sigma / float(np.mean(g.f))
                    cov = (np.eye(3) - np.outer(d, d)) * s_lat ** 2 \
                        + np.outer(d, d) * opt.init_depth_sigma_m ** 2
                    self._spawn(t, point, cov)
            return len(self.tracks) - n0
        for ai in range(len(cams)):
            for bi in range(ai + 1, len(cams)):
                a, b = cams[ai], cams[bi]
                ka = np.nonzero(free[a])[0]
                kb = np.nonzero(free[b])[0]
                if not ka.size or not kb.size:
                    continue
                ga, gb = self.geom[a], self.geom[b]
                da = np.c_[xy[a][ka], np.ones(ka.size)] @ ga.R  # rows: R^T d
                db = np.c_[xy[b][kb], np.ones(kb.size)] @ gb.R
                da /= np.linalg.norm(da, axis=1, keepdims=True)
                db /= np.linalg.norm(db, axis=1, keepdims=True)
                gap, s1, s2 = _pair_gaps(ga.center, da, gb.center, db)
                ok = (gap <= self.fopt.max_gap_m) & (s1 > 0) & (s2 > 0)
                while ok.any() and len(self.tracks) < opt.max_tracks:
                    flat = np.where(ok, gap, np.inf)
                    r, c = np.unravel_index(int(np.argmin(flat)), flat.shape)
                    meas = np.array([xy[a][ka[r]], xy[b][kb[c]]])
                    body = np.eye(3) * self.fopt.point_sigma_m ** 2
                    point, cov, _ = kalman.triangulate_rays([ga, gb], meas, sigma, body)
                    if (np.all(np.isfinite(point)) and self.board.signed_distance(point)[0] > 0
                            and not self._near_track(point)):
                        self._spawn(t, point, cov)
                    free[a][ka[r]] = False
                    free[b][kb[c]] = False
                    ok[r, :] = False
                    ok[:, c] = False
        return len(self.tracks) - n0

    def _claim_bodies(self, xy: list[NDArray[np.float64] | None],
                      free: list[NDArray[np.bool_]], assigned: dict[int, dict[int, int]],
                      updated: set[int]) -> None:
        """Left-over detections on the image of a dart whose detection a confirmed
        trajectory took in this step are no longer free: close up the segmentation finds
        the flights and the barrel as separate darts, and pairing such parts across the
        cameras (or with the other dart's) gives ghost points that the 3D test of
        :meth:`_near_track` cannot tell from a new dart. The dart's image is the segment
        ``body_length_m`` either side of the taken detection along the projected flight,
        ``body_halfwidth_m`` wide: anchored on what the trajectory took, not on where it
        is predicted, so a trajectory gone astray claims nothing of the dart it lost. Only
        well-established trajectories (``coast_min_updates``) of darts in flight
        (``body_min_speed``) claim: a young one may have taken a dart-coloured object beside
        its dart, and a slow one is such an object, whose neighbours it would block."""
        opt = self.options
        L = opt.body_length_m
        for tr in self.tracks:
            speed = float(np.linalg.norm(tr.x[3:]))
            if (not (tr.confirmed and tr.id in updated) or speed < opt.body_min_speed
                    or tr.updates < opt.coast_min_updates):
                continue
            ahead = tr.x[3:] / speed
            pts = np.stack([tr.x[:3], tr.x[:3] - L * ahead, tr.x[:3] + L * ahead])
            for i, k in assigned[tr.id].items():
                if xy[i] is None or not free[i].any():
                    continue
                g = self.geom[i]
                pc = pts @ g.R.T + g.t
                if np.any(pc[:, 2] <= 0.05):
                    continue
                proj = pc[:, :2] / pc[:, 2:]
                a = xy[i][k] + proj[1] - proj[0]  # the segment, normalised coordinates
                ab = proj[2] - proj[1]
                w = xy[i] - a
                s = np.clip((w @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
                dist = np.linalg.norm(w - s[:, None] * ab, axis=1)
                lim = (opt.body_halfwidth_m / float(pc[0, 2])
                       + 3.0 * self.fopt.pixel_sigma_px / float(g.f.mean()))
                free[i] &= dist > lim

    def _drop_duplicates(self, tracks: list[Track]) -> list[Track]:
        """Of two trajectories of one dart seen twice (e.g. flights and barrel), keep the one
        with more measurements.

        Two trajectories are one dart when they lie closer than ``min_separation_m`` (and
        within ``lateral_separation_m`` of the kept one's flight line) and
        their velocities agree within the chi-square gate of their joint velocity covariance
        (the track-to-track test of Bar-Shalom, "Multitarget-Multisensor Tracking", 1990),
        unless both, confirmed, were updated in the same steps by detections of their own
        (association gives each detection to one trajectory) at least ``confirm_hits``
        times: two darts in flight at once may pass within a few centimetres of each other,
        one overtaking the other, and one may coast out of view near the board while the
        other is still seen.
        """
        lim = self.options.min_separation_m
        order = sorted(tracks, key=lambda tr: (-tr.updates, tr.id))
        kept: list[Track] = []
        for tr in order:
            need = self.options.confirm_hits
            if any(self._same_dart(tr, k, lim) and tr.together.get(k.id, 0) < need
                   for k in kept):
                self.deleted.append(tr)
                continue
            kept.append(tr)
        return sorted(kept, key=lambda tr: tr.id)

    def _close(self, tr: Track, point: NDArray[np.float64], lim: float) -> bool:
        """Whether ``point`` may be another view of the dart of ``tr``: within ``lim`` and,
        once its flight direction is known, within ``lateral_separation_m`` of that line."""
        d = point - tr.x[:3]
        if float(np.linalg.norm(d)) >= lim:
            return False
        v = tr.x[3:]
        speed = float(np.linalg.norm(v))
        if not tr.confirmed or speed <= self.options.min_speed:
            return True
        along = float(d @ v) / speed
        lateral = float(np.sqrt(max(float(d @ d) - along * along, 0.0)))
        return lateral < self.options.lateral_separation_m

    def _same_dart(self, a: Track, b: Track, lim: float) -> bool:
        if not self._close(b, a.x[:3], lim):
            return False
        dv = a.x[3:] - b.x[3:]
        S = a.P[3:, 3:] + b.P[3:, 3:]
        try:
            d2 = float(dv @ np.linalg.solve(S, dv))
        except np.linalg.LinAlgError:
            return True
        return not d2 > self._gate_v

    def _visible(self, tr: Track) -> bool:
        """Whether a camera should see the trajectory now (its point inside an image)."""
        for g, cam in zip(self.geom, self.rig.cameras, strict=True):
            pc = g.R @ tr.x[:3] + g.t
            if pc[2] <= 0.05:
                continue
            u = g.f[0] * pc[0] / pc[2] + g.c[0]
            v = g.f[1] * pc[1] / pc[2] + g.c[1]
            w, h = cam.image_size
            m = self.options.edge_margin_px
            if m <= u <= w - 1 - m and m <= v <= h - 1 - m:
                return True
        return False

    def _near_track(self, point: NDArray[np.float64]) -> bool:
        """Whether a trajectory lies within ``min_separation_m`` and, once confirmed, within
        ``lateral_separation_m`` of its flight line (the same dart seen twice)."""
        lim = self.options.min_separation_m
        return any(self._close(tr, point, lim) for tr in self.tracks)

    def _reports(self, updated: set[int]) -> tuple[TrackReport, ...]:
        out = []
        for tr in self.tracks:
            speed = float(np.linalg.norm(tr.x[3:]))
            if speed < self.options.min_speed:
                imp: Impact | NoImpact = NoImpact(f"trajectory too slow ({speed:.2f} m/s)")
            else:
                imp = predict_impact(tr.x, tr.P, self.board, self.g,
                                     drag_per_m=self.fopt.drag_per_m,
                                     horizon_s=self.options.horizon_s)
            out.append(TrackReport(tr.id, tr.confirmed, tr.x.copy(), tr.P.copy(),
                                   tr.id in updated, tr.updates, imp))
        return tuple(out)


def _pair_gaps(o1, d1, o2, d2):
    """Gaps (Ka, Kb) and ray parameters of the shortest segments between all ray pairs."""
    w0 = o1 - o2
    b = d1 @ d2.T  # (Ka, Kb)
    d = d1 @ w0  # (Ka,)
    e = d2 @ w0  # (Kb,)
    denom = 1.0 - b * b
    safe = np.where(denom > 1e-12, denom, 1.0)
    s1 = (b * e[None, :] - d[:, None]) / safe
    s2 = (e[None, :] - b * d[:, None]) / safe
    p1 = o1 + s1[..., None] * d1[:, None, :]
    p2 = o2 + s2[..., None] * d2[None, :, :]
    gap = np.linalg.norm(p1 - p2, axis=-1)
    gap = np.where(denom > 1e-12, gap, np.inf)
    return gap, s1, s2


def _nis2(d: NDArray[np.float64], S: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d_k^T S^-1 d_k`` for residuals ``d`` (K, 2) and one 2x2 covariance ``S``, in closed
    form (``np.linalg.inv`` and ``einsum`` cost ten times more at this size); inf where
    ``S`` is singular."""
    a, b, c = float(S[0, 0]), float(S[0, 1]), float(S[1, 1])
    det = a * c - b * b
    if not det > 0:
        return np.full(d.shape[0], np.inf)
    x, y = d[:, 0], d[:, 1]
    return (c * x * x - 2.0 * b * x * y + a * y * y) / det


def _tuple_costs(S: NDArray[np.float64], resid: list[NDArray[np.float64]],
                 nis: list[NDArray[np.float64]], gate: float, limit: int
                 ) -> list[tuple[float, tuple[int, ...]]] | None:
    """Every choice of one gated detection (or none, -1) per camera, with its cost, sorted.

    The cost of a choice is the NIS of the stacked residuals of the cameras it takes from
    (under their joint innovation covariance, the cameras' block of ``S`` (2K, 2K)) plus
    ``gate`` per camera it takes nothing from. ``resid[k]`` (N_k, 2) are camera k's
    residuals and ``nis[k]`` (N_k,) their own NIS (the cost of a one-camera choice); a
    detection is a candidate when that passes the gate. One inverse per subset of two or
    more cameras serves all the choices of that subset. None when the choices exceed
    ``limit``.
    """
    K = len(nis)
    gated = [np.flatnonzero(n <= gate).tolist() for n in nis]
    if int(np.prod([len(g) + 1 for g in gated])) > limit:
        return None
    scored: list[tuple[float, tuple[int, ...]]] = []
    for subset in range(1 << K):
        sel = [k for k in range(K) if subset >> k & 1]
        if any(not gated[k] for k in sel):
            continue
        miss = gate * (K - len(sel)) if len(sel) < K else 0.0  # no inf * 0 = NaN
        if len(sel) <= 1:
            if not sel:
                scored.append((miss, (-1,) * K))
                continue
            k = sel[0]
            blank = [-1] * K
            for j in gated[k]:
                blank[k] = j
                scored.append((float(nis[k][j]) + miss, tuple(blank)))
            continue
        if len(sel) == K:
            block = S
        else:
            idx = np.array([(2 * k, 2 * k + 1) for k in sel]).ravel()
            block = S[np.ix_(idx, idx)]
        try:
            Si = np.linalg.inv(block)
        except np.linalg.LinAlgError:
            continue
        combos = list(product(*[gated[k] for k in sel]))
        C = np.array(combos)  # (M, len(sel))
        D = np.concatenate([resid[k][C[:, j]] for j, k in enumerate(sel)], axis=1)
        cost = ((D.dot(Si) * D).sum(axis=1) + miss).tolist()
        for c, combo in zip(cost, combos, strict=True):
            full = [-1] * K
            for k, j in zip(sel, combo, strict=True):
                full[k] = j
            scored.append((c, tuple(full)))
    scored.sort(key=lambda q: q[0])
    return scored
