"""Kalman filter, impact prediction, smoother, manager and orientation on exact and noisy data."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.sim import darts as sd
from sensorimotor.tracking import kalman as kf
from sensorimotor.tracking.impact import Board, NoImpact, predict_impact
from sensorimotor.tracking.manager import CameraObservation, ManagerOptions, TrajectoryManager
from sensorimotor.tracking.orientation import axis_from_views, image_axis
from sensorimotor.tracking.smoother import rts_smooth

G = sd.GRAVITY
BOARD = sd.dart_board()


def _ballistic(p0, v0, t):
    t = np.asarray(t)[:, None]
    return p0 + v0 * t + 0.5 * G * t * t, v0 + G * t


def _throw(rng, drag=0.0, wobble=0.0):
    return sd.sample_throw(rng, sd.ThrowOptions(drag_per_m=drag, wobble_rad=(wobble, wobble)))


def test_predict_is_exact_for_a_ballistic_particle():
    p0, v0 = np.array([0.1, 0.2, 2.5]), np.array([0.3, 1.5, -6.0])
    x, P = np.concatenate([p0, v0]), np.eye(6)
    t = 0.0
    for dt in [0.004, 0.0061, 0.005, 0.0123]:  # variable time steps
        x, P, _ = kf.predict(x, P, dt, G, 0.0)
        t += dt
    p, v = _ballistic(p0, v0, [t])
    np.testing.assert_allclose(x, np.concatenate([p[0], v[0]]), atol=1e-12)


def test_impact_closed_form_matches_the_parabola():
    p0, v0 = np.array([0.1, 0.2, 2.5]), np.array([0.3, 1.5, -6.0])
    imp = predict_impact(np.concatenate([p0, v0]), np.eye(6) * 1e-6, BOARD, G)
    assert imp
    tau = imp.time_to_impact
    p, _ = _ballistic(p0, v0, [tau])
    assert abs(p[0, 2]) < 1e-12  # on the plane z = 0
    np.testing.assert_allclose(imp.hit_world, p[0], atol=1e-12)
    np.testing.assert_allclose(imp.hit_board, [p[0, 0], p[0, 1]], atol=1e-12)
    # first-order covariance against a Monte-Carlo spread
    rng = np.random.default_rng(0)
    P = np.diag([1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2])
    imp = predict_impact(np.concatenate([p0, v0]), P, BOARD, G)
    xs = rng.multivariate_normal(np.concatenate([p0, v0]), P, 4000)
    hits = np.array([predict_impact(x, P, BOARD, G).hit_board for x in xs])
    np.testing.assert_allclose(np.cov(hits.T), imp.cov_board, rtol=0.1, atol=1e-4)


def test_impact_with_drag_matches_the_simulator():
    rng = np.random.default_rng(3)
    th = _throw(rng, drag=0.008)
    t_hit, hit = sd.impact_truth(th, BOARD)
    imp = predict_impact(np.concatenate([th.p0, th.v0]), np.eye(6) * 1e-8, BOARD, G,
                         drag_per_m=0.008, drag_step_s=0.002)
    assert np.linalg.norm(imp.hit_world - hit) < 1e-3
    assert abs(imp.time_to_impact - (t_hit - th.t0)) < 1e-3


def test_no_impact_values():
    P = np.eye(6)
    away = predict_impact(np.array([0, 0, 2.0, 0, 0, 5.0]), P, BOARD, G)
    assert not away and "away" in away.reason
    behind = predict_impact(np.array([0, 0, -0.1, 0, 0, -5.0]), P, BOARD, G)
    assert isinstance(behind, NoImpact) and "behind" in behind.reason
    nan = predict_impact(np.array([np.nan, 0, 2.0, 0, 0, -5.0]), P, BOARD, G)
    assert not nan and "finite" in nan.reason
    far = predict_impact(np.array([0, 0, 50.0, 0, 0, -1.0]), P, BOARD, G, horizon_s=2.0)
    assert not far and "within" in far.reason


def _exact_observations(rig, th, times, noise=0.0, rng=None):
    com, _, _ = sd.flight(th, times)
    obs = []
    for k in range(len(times)):
        row = []
        for c in range(len(rig)):
            uv = rig.project(c, com[k:k + 1])
            if noise:
                uv = uv + rng.normal(0, noise, uv.shape)
            row.append(CameraObservation(uv))
        obs.append(row)
    return com, obs


@pytest.mark.parametrize("method", ["triangulate", "planes", "pinhole"])
def test_noise_free_filter_reproduces_path_and_hit(method):
    rng = np.random.default_rng(1)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    t_hit, hit = sd.impact_truth(th, BOARD)
    times = np.arange(0.0, 0.2, 0.005)
    com, obs = _exact_observations(rig, th, times)
    fopt = kf.FilterOptions(accel_noise=0.0, pixel_sigma_px=1e-3, point_sigma_m=0.0,
                            along_sigma_m=0.0, gate_probability=1.0)
    m = TrajectoryManager(rig, BOARD, fopt, ManagerOptions(method=method, min_speed=0.0))
    for t, row in zip(times, obs, strict=True):
        res = m.step(float(t), row)
    tr = res.primary
    assert tr is not None and len(res.tracks) == 1
    np.testing.assert_allclose(tr.x[:3], com[-1], atol=2e-5)
    assert np.linalg.norm(tr.impact.hit_world - hit) < 1e-4
    assert abs(tr.impact.time_to_impact - (t_hit - times[-1])) < 1e-4


def test_plane_rows_and_triangulation_agree_on_noise_free_data():
    rng = np.random.default_rng(5)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    times = np.arange(0.0, 0.15, 0.005)
    _, obs = _exact_observations(rig, th, times)
    fopt = kf.FilterOptions(pixel_sigma_px=0.5, point_sigma_m=0.0, along_sigma_m=0.0)
    states = {}
    for method in ("triangulate", "planes"):
        m = TrajectoryManager(rig, BOARD, fopt, ManagerOptions(method=method))
        for t, row in zip(times, obs, strict=True):
            res = m.step(float(t), row)
        states[method] = res.tracks[0].x
    np.testing.assert_allclose(states["triangulate"], states["planes"], atol=2e-3)


@pytest.mark.parametrize("method", ["planes", "pinhole"])
def test_single_camera_updates_converge(method):
    rng = np.random.default_rng(7)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    t_hit, hit = sd.impact_truth(th, BOARD)
    times = np.arange(0.0, t_hit - 0.08, 0.005)
    com, obs = _exact_observations(rig, th, times, noise=0.3, rng=rng)
    fopt = kf.FilterOptions(point_sigma_m=0.0, along_sigma_m=0.0, pixel_sigma_px=0.3)
    geom = kf.camera_geometry(rig)
    x, P = kf.initial_state(com[0] + [0.03, -0.02, 0.15], np.eye(3) * 0.2 ** 2, fopt)
    first = predict_impact(x, P, BOARD, G)
    for k in range(1, len(times)):
        x, P, _ = kf.predict(x, P, times[k] - times[k - 1], G, fopt.accel_noise)
        c = k % 2  # only one camera per frame, alternating (as with unsynchronised cameras)
        uv = obs[k][c].uv
        if method == "planes":
            res, H, R = kf.plane_rows([geom[c]], rig.cameras[c].normalize(uv), x,
                                      fopt.pixel_sigma_px)
        else:
            upx = rig.cameras[c].normalize(uv) * geom[c].f + geom[c].c
            res, H, R = kf.pinhole_rows([geom[c]], upx, x, fopt.pixel_sigma_px)
        up = kf.update(x, P, res, H, R, kf.gate_threshold(2, 0.9999))
        x, P = up.x, up.P
    imp = predict_impact(x, P, BOARD, G)
    err = np.linalg.norm(imp.hit_board - BOARD.to_board(hit)[0])
    assert err < 0.01
    assert np.trace(imp.cov_board) < 0.1 * np.trace(first.cov_board if first else np.eye(2))


def test_gate_rejects_a_planted_outlier():
    x = np.array([0, 0, 2.0, 0, 0, -6.0])
    P = np.eye(6) * 1e-4
    res, H, R = kf.point_rows(np.array([0.0, 0.0, 2.0]), np.eye(3) * 1e-6, x)
    ok = kf.update(x, P, res, H, R, kf.gate_threshold(3, 0.9999))
    assert ok.accepted and ok.nis < 1
    res, H, R = kf.point_rows(np.array([0.0, 0.2, 2.0]), np.eye(3) * 1e-6, x)
    bad = kf.update(x, P, res, H, R, kf.gate_threshold(3, 0.9999))
    assert not bad.accepted and bad.nis > 100
    np.testing.assert_array_equal(bad.x, x)
    nan = kf.update(x, P, np.array([np.nan, 0, 0]), H, R, 10.0)
    assert not nan.accepted


def test_manager_rejects_outlier_inside_a_track():
    rng = np.random.default_rng(2)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    times = np.arange(0.0, 0.2, 0.005)
    com, obs = _exact_observations(rig, th, times, noise=0.3, rng=rng)
    shift = np.array([0.0, 150.0])
    obs[25] = [CameraObservation(o.uv + shift) for o in obs[25]]  # planted outlier
    m = TrajectoryManager(rig, BOARD)
    for k, (t, row) in enumerate(zip(times, obs, strict=True)):
        res = m.step(float(t), row)
        if k == 25:  # the outlier updated nothing; it may start a tentative trajectory
            assert res.used == 0
            assert sum(tr.updated for tr in res.tracks) == 0
    assert res.primary is not None and len([tr for tr in res.tracks if tr.confirmed]) == 1
    assert np.linalg.norm(res.primary.x[:3] - com[-1]) < 0.01


def test_manager_recovers_from_a_false_first_measurement():
    rng = np.random.default_rng(4)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    t_hit, hit = sd.impact_truth(th, BOARD)
    times = np.arange(0.0, t_hit - 0.1, 0.005)
    com, obs = _exact_observations(rig, th, times, noise=0.3, rng=rng)
    # the first frame holds only a false measurement: a point 0.3 m beside the dart
    false = com[0] + [0.3, 0.1, -0.2]
    obs[0] = [CameraObservation(rig.project(c, false[None])) for c in range(2)]
    m = TrajectoryManager(rig, BOARD)
    first_ids = None
    for k, (t, row) in enumerate(zip(times, obs, strict=True)):
        res = m.step(float(t), row)
        if k == 0:
            first_ids = {tr.id for tr in res.tracks}
    assert first_ids  # the false measurement did start a trajectory ...
    prim = res.primary
    assert prim is not None and prim.id not in first_ids  # ... but the dart got its own
    assert np.linalg.norm(prim.impact.hit_world - hit) < 0.01


def test_manager_bad_input_values():
    rng = np.random.default_rng(6)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    times = np.arange(0.0, 0.1, 0.005)
    _, obs = _exact_observations(rig, th, times)
    m = TrajectoryManager(rig, BOARD)
    m.step(0.0, obs[0])
    m.step(0.005, obs[1])
    assert m.step(0.005, obs[2]).skipped == "duplicate timestamp"
    assert m.step(0.001, obs[2]).skipped == "timestamp out of order"
    assert m.step(float("nan"), obs[2]).skipped
    # a camera drops out: the other one still updates (plane rows)
    res = m.step(0.010, [obs[2][0], None])
    assert res.used == 1
    # NaN detections are ignored
    res = m.step(0.015, [CameraObservation(np.array([[np.nan, 1.0]])), obs[3][1]])
    assert res.used == 1
    with pytest.raises(ValueError, match="observations"):
        m.step(0.02, [None])
    # a dart that never appears: no trajectory, no prediction
    m2 = TrajectoryManager(rig, BOARD)
    for t in times:
        res = m2.step(float(t), [CameraObservation(np.zeros((0, 2))), None])
    assert res.primary is None and not res.tracks


def test_rts_smoother_keeps_gravity_and_beats_the_filter():
    rng = np.random.default_rng(8)
    p0, v0 = np.array([0.0, 0.2, 2.5]), np.array([0.1, 1.5, -6.0])
    times = np.cumsum(rng.uniform(0.004, 0.006, 60))
    times -= times[0]
    truth, vel = _ballistic(p0, v0, times)
    q = 0.01
    x, P = kf.initial_state(truth[0] + rng.normal(0, 0.003, 3), np.eye(3) * 0.003 ** 2,
                            kf.FilterOptions())
    xs, Ps = [], []
    for k, t in enumerate(times):
        if k:
            x, P, _ = kf.predict(x, P, t - times[k - 1], G, q)
        res, H, R = kf.point_rows(truth[k] + rng.normal(0, 0.003, 3), np.eye(3) * 0.003 ** 2, x)
        up = kf.update(x, P, res, H, R)
        x, P = up.x, up.P
        xs.append(x)
        Ps.append(P)
    xs, Ps = np.array(xs), np.array(Ps)
    xsm, _ = rts_smooth(xs, Ps, times, G, q)
    err_f = np.linalg.norm(xs[:, 3:] - vel, axis=1)[5:].mean()
    err_s = np.linalg.norm(xsm[:, 3:] - vel, axis=1)[5:].mean()
    assert err_s < 0.5 * err_f
    # dropping the gravity input (as filterpy's smoother does) biases the result
    xsm0, _ = rts_smooth(xs, Ps, times, np.zeros(3), q)
    assert np.linalg.norm(xsm0[:, :3] - truth, axis=1).mean() > \
        2 * np.linalg.norm(xsm[:, :3] - truth, axis=1).mean()
    with pytest.raises(ValueError, match="times"):
        rts_smooth(xs, Ps, times[::-1], G, q)


def test_axis_from_two_views():
    rng = np.random.default_rng(9)
    rig = sd.dart_rig(2, rng)
    p = np.array([0.05, 0.1, 1.2])
    axis = np.array([0.2, 0.3, -1.0])
    axis /= np.linalg.norm(axis)
    ra, rb = [], []
    for c in range(2):
        for pt, lst in ((p, ra), (p + 0.05 * axis, rb)):
            lst.append(pt - rig.center(c))
    got = axis_from_views(np.stack([rig.center(0), rig.center(1)]), np.array(ra),
                          np.array(rb))
    assert abs(abs(got @ axis) - 1) < 1e-9
    # one view cannot fix the axis
    assert np.isnan(axis_from_views(rig.center(0)[None], np.array(ra[:1]),
                                    np.array(rb[:1]))).all()


def test_image_axis_of_a_bar():
    mask = np.zeros((60, 60), np.uint8)
    for s in np.linspace(-15, 15, 200):
        mask[int(30 + 0.5 * s), int(30 + s)] = 1
    d = image_axis(mask, (0, 0), np.array([30.0, 30.0]), 25)
    assert abs(abs(d @ (np.array([1, 0.5]) / np.hypot(1, 0.5))) - 1) < 1e-2
    blob = np.zeros((60, 60), np.uint8)
    blob[25:35, 25:35] = 1
    assert np.isnan(image_axis(blob, (0, 0), np.array([30.0, 30.0]))).all()


def test_options_validation():
    with pytest.raises(ValueError, match="method"):
        ManagerOptions(method="magic")
    with pytest.raises(ValueError, match="gravity"):
        kf.FilterOptions(gravity=(0, np.nan, 0))
    with pytest.raises(ValueError, match="normal"):
        Board(point=np.zeros(3), normal=np.zeros(3), up=np.array([0, 1.0, 0]))
    with pytest.raises(ValueError, match="up"):
        Board(point=np.zeros(3), normal=np.array([0, 1.0, 0]), up=np.array([0, 2.0, 0]))


def test_dart_flying_away_gives_no_prediction():
    rng = np.random.default_rng(10)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    away = sd.Throw(**{**th.__dict__, "p0": np.array([0.0, 0.1, 1.0]),
                       "v0": np.array([0.0, 1.0, 5.0])})
    times = np.arange(0.0, 0.1, 0.005)
    _, obs = _exact_observations(rig, away, times, noise=0.3, rng=rng)
    m = TrajectoryManager(rig, BOARD)
    for t, row in zip(times, obs, strict=True):
        res = m.step(float(t), row)
    assert res.primary is None
    confirmed = [tr for tr in res.tracks if tr.confirmed]
    assert confirmed and all("away" in tr.impact.reason for tr in confirmed)


def test_smooth_a_managed_track():
    from sensorimotor.tracking.smoother import smooth_history

    rng = np.random.default_rng(13)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    times = np.arange(0.0, 0.2, 0.005)
    _, obs = _exact_observations(rig, th, times, noise=0.5, rng=rng)
    m = TrajectoryManager(rig, BOARD, options=ManagerOptions(keep_history=True))
    for t, row in zip(times, obs, strict=True):
        m.step(float(t), row)
    tr = m.tracks[0]
    ts, xsm, _ = smooth_history(tr.history, G, m.fopt.accel_noise)
    truth, _, _ = sd.flight(th, ts)
    filt = np.array([h[1][:3] for h in tr.history])
    assert np.abs(xsm[:, :3] - truth).mean() < np.abs(filt - truth).mean()
    with pytest.raises(ValueError, match="history"):
        smooth_history([], G, 1.0)


def test_manager_keeps_two_darts_passing_close_by():
    """One dart overtakes another 3 cm beside it: both stay tracked, neither swaps (the
    old rule dropped the younger trajectory as a duplicate within 12 cm)."""
    rng = np.random.default_rng(11)
    rig = sd.dart_rig(2, rng)
    times = np.arange(0.0, 0.2, 0.005)
    pa, _ = _ballistic(np.array([0.0, 0.0, 2.4]), np.array([0.0, 1.2, -7.0]), times)
    # B starts 0.25 m behind A, 1.3 m/s faster, passing 3 cm beside it at t = 0.1 s
    pb, _ = _ballistic(np.array([0.03, 0.0, 2.65]), np.array([0.0, 1.2, -9.5]), times)
    m = TrajectoryManager(rig, BOARD)
    owner: dict[int, int] = {}
    for k, t in enumerate(times):
        row = []
        for c in range(2):
            uv = rig.project(c, np.stack([pa[k], pb[k]]))
            uv = uv + rng.normal(0.0, 0.2, uv.shape)
            row.append(CameraObservation(uv[rng.permutation(2)]))
        res = m.step(float(t), row)
        for tr in res.tracks:
            if not tr.confirmed:
                continue
            d = [np.linalg.norm(tr.x[:3] - pa[k]), np.linalg.norm(tr.x[:3] - pb[k])]
            j = int(np.argmin(d))
            assert d[j] < (0.01 if k >= 10 else 0.08)
            assert owner.setdefault(tr.id, j) == j  # no swap
    assert sorted(owner.values()) == [0, 1]
    assert len([tr for tr in res.tracks if tr.confirmed]) == 2


def test_manager_keeps_a_dart_missed_for_a_frame_beside_another():
    """Two darts 10 cm apart at nearly the same velocity: one missed for two frames (merged
    in the image, or out of view near the board) is still its own dart, not a duplicate."""
    rng = np.random.default_rng(12)
    rig = sd.dart_rig(2, rng)
    times = np.arange(0.0, 0.15, 0.005)
    pa, _ = _ballistic(np.array([0.0, 0.0, 2.4]), np.array([0.0, 1.2, -7.0]), times)
    pb, _ = _ballistic(np.array([0.16, 0.0, 2.4]), np.array([-0.4, 1.2, -7.0]), times)
    m = TrajectoryManager(rig, BOARD)
    for k, t in enumerate(times):
        pts = [pa[k]] if k in (24, 25) else [pa[k], pb[k]]  # B unseen in two frames
        row = [CameraObservation(rig.project(c, np.stack(pts))
                                 + rng.normal(0.0, 0.2, (len(pts), 2))) for c in range(2)]
        res = m.step(float(t), row)
    assert np.linalg.norm(pa[-1] - pb[-1]) < 0.12
    conf = [tr for tr in res.tracks if tr.confirmed]
    assert len(conf) == 2
    for p in (pa[-1], pb[-1]):
        assert min(np.linalg.norm(tr.x[:3] - p) for tr in conf) < 0.01


def test_manager_two_darts_overlapping_in_one_view():
    """Dart B 20 cm behind dart A on camera 0's line of sight: camera 0 sees one blob
    between them, which neither trajectory takes (it lies on neither); camera 1 still
    gives each its own detection."""
    rng = np.random.default_rng(13)
    rig = sd.dart_rig(2, rng)
    a = np.array([0.0, 0.0, 2.4])
    ray = a - rig.cam2world[0][:3, 3]
    b = a + 0.2 * ray / np.linalg.norm(ray)
    m = TrajectoryManager(rig, BOARD)
    for p in (a, b):
        m._spawn(0.0, p, np.eye(3) * 1e-6)
    blob = rig.project(0, np.stack([a, b])).mean(axis=0, keepdims=True)
    xy = [rig.cameras[0].normalize(blob),
          rig.cameras[1].normalize(rig.project(1, np.stack([b, a])))]
    assigned, free = m._associate(xy)
    ida, idb = (tr.id for tr in m.tracks)
    assert assigned[ida] == {1: 1} and assigned[idb] == {1: 0}
    assert free[0].tolist() == [True]
    far = TrajectoryManager(rig, BOARD, options=ManagerOptions(unresolved_px=0.0))
    for p in (a, b):
        far._spawn(0.0, p, np.eye(3) * 1e-6)
    assigned, _ = far._associate(xy)
    assert sum(0 in v for v in assigned.values()) == 1  # without the rule one takes the blob


def test_manager_starts_a_dart_appearing_beside_another():
    """A second dart appearing 8 cm beside a tracked one (within ``min_separation_m``, but
    off its flight line) gets its own trajectory; one on the flight line does not."""
    rng = np.random.default_rng(14)
    rig = sd.dart_rig(2, rng)
    times = np.arange(0.0, 0.15, 0.005)
    v = np.array([0.0, 1.2, -7.0])
    pa, _ = _ballistic(np.array([0.0, 0.0, 2.4]), v, times)
    side = np.cross(v, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    for offset, expected in ((0.08 * side, 2), (0.08 * v / np.linalg.norm(v), 1)):
        m = TrajectoryManager(rig, BOARD)
        for k, t in enumerate(times):
            pts = [pa[k]] if k < 10 else [pa[k], pa[k] + offset]
            row = [CameraObservation(rig.project(c, np.stack(pts))
                                     + rng.normal(0.0, 0.2, (len(pts), 2))) for c in range(2)]
            res = m.step(float(t), row)
        assert len([tr for tr in res.tracks if tr.confirmed]) == expected


def test_manager_starts_no_ghost_from_a_second_view_of_a_dart_body():
    """Close up the segmentation finds a tracked dart's flights or barrel as another dart.
    Paired with a detection in the other camera on the same viewline, such a part gives a
    consistent 3D point far from the dart (no 3D test can tell it from a new dart): it
    must start no trajectory, while the dart itself stays tracked."""
    rng = np.random.default_rng(15)
    rig = sd.dart_rig(2, rng)
    times = np.arange(0.0, 0.2, 0.005)
    v = np.array([0.0, 1.2, -7.0])
    pa, va = _ballistic(np.array([0.0, 0.0, 2.4]), v, times)
    for claim in (True, False):
        m = TrajectoryManager(rig, BOARD, options=ManagerOptions(
            body_length_m=0.15 if claim else 0.0, body_halfwidth_m=0.03 if claim else 0.0))
        spawned = 0
        for k, t in enumerate(times):
            uv = [rig.project(c, pa[k:k + 1]) for c in range(2)]
            if k >= 20:  # once established: the barrel, 6 cm ahead, seen by camera 0 ...
                part = pa[k] + 0.06 * va[k] / np.linalg.norm(va[k])
                ray = part - rig.cam2world[0][:3, 3]
                ghost = part + 0.3 * ray / np.linalg.norm(ray)  # ... on the ghost's viewline
                uv[0] = np.vstack([uv[0], rig.project(0, part[None])])
                uv[1] = np.vstack([uv[1], rig.project(1, ghost[None])])
            res = m.step(float(t), [CameraObservation(u + rng.normal(0.0, 0.2, u.shape))
                                    for u in uv])
            if k >= 20:
                spawned += res.spawned
        assert (spawned == 0) if claim else (spawned >= 1)  # without the rule: a ghost
        conf = [tr for tr in res.tracks if tr.confirmed]
        assert min(np.linalg.norm(tr.x[:3] - pa[-1]) for tr in conf) < 0.01


def test_instrumental_plane_rows_equal_the_pinhole_update_scaled_by_depth():
    rng = np.random.default_rng(16)
    rig = sd.dart_rig(2, rng)
    geom = list(kf.camera_geometry(rig))
    x = np.array([0.05, 0.1, 1.8, 0.2, 1.0, -6.0])
    truth = x[:3] + np.array([0.01, -0.02, 0.2])  # the measured point: off the prediction
    xy = np.array([rig.cameras[c].normalize(rig.project(c, truth[None]))[0] for c in range(2)])
    res_m, H_m, _ = kf.plane_rows(geom, xy, x, 0.5)
    res_i, H_i, _ = kf.plane_rows(geom, xy, x, 0.5, instrumental=True)
    np.testing.assert_allclose(res_i, res_m)  # the same measured constraint ...
    upx = xy * np.array([g.f for g in geom]) + np.array([g.c for g in geom])
    res_p, H_p, _ = kf.pinhole_rows(geom, upx, x, 0.5)
    z = np.repeat([(g.R @ x[:3] + g.t)[2] for g in geom], 2)
    f = np.concatenate([g.f for g in geom])
    np.testing.assert_allclose(H_i, H_p * (z / f)[:, None], atol=1e-12)  # ... EKF rows
    np.testing.assert_allclose(res_i, res_p * z / f, atol=1e-12)
    assert np.abs(H_m - H_i).max() > 1e-3  # the measured rows differ: the biased estimator


def test_one_camera_manager_tracks_with_instrumental_plane_rows():
    """One camera alone: plane rows from the measured bearing drift in depth (the
    pseudo-linear estimator's bias); from the predicted bearing the hit converges."""
    rng = np.random.default_rng(17)
    seq = sd.simulate_throws(rng, n_cameras=1, n_darts=1, render=False)
    obs = sd.analytic_observations(rng, seq, outlier_probability=0.0, point_sigma_m=0.004)
    errs = {}
    for inst in (False, True):
        m = TrajectoryManager(seq.scene.rig, seq.scene.board, kf.FilterOptions(),
                              ManagerOptions(instrumental_planes=inst))
        last = None
        for f, row in enumerate(obs):
            if not np.isfinite(seq.times[f, 0]):
                continue
            res = m.step(float(seq.times[f, 0]), row[:1])
            if res.primary is not None and seq.times[f, 0] < seq.darts[0].t_impact:
                last = res.primary.impact.hit_board
        errs[inst] = np.linalg.norm(last - seq.darts[0].hit_board)
    assert errs[True] < 0.03
    assert errs[False] > 2 * errs[True]


def test_pinhole_rows_are_the_projection_and_its_jacobian():
    rng = np.random.default_rng(31)
    seq = sd.simulate_throws(rng, n_cameras=3, render=False)
    rig = seq.scene.rig
    geom = kf.camera_geometry(rig)
    x = np.concatenate([seq.darts[0].com[10], seq.darts[0].throw.v0])
    uv = rng.normal(320.0, 50.0, (3, 2))

    def pixels(p):  # the ideal (undistorted) pinhole projection of every camera
        out = []
        for g in geom:
            X, Y, Z = g.R @ p + g.t
            out += [g.f[0] * X / Z + g.c[0], g.f[1] * Y / Z + g.c[1]]
        return np.array(out)

    res, H, R = kf.pinhole_rows(list(geom), uv, x, 0.8)
    np.testing.assert_allclose(res, uv.ravel() - pixels(x[:3]), atol=1e-9)
    J = np.stack([(pixels(x[:3] + e) - pixels(x[:3] - e)) / 2e-6 for e in np.eye(3) * 1e-6],
                 axis=1)
    np.testing.assert_allclose(H[:, :3], J, rtol=1e-5)
    assert np.all(H[:, 3:] == 0)
    np.testing.assert_allclose(R, np.eye(6) * 0.64)
    # the body spread seen through each camera's own rows only, capped in pixels
    B = np.diag([0.04, 0.01, 0.01]) ** 2
    _, H2, R2 = kf.pinhole_rows(list(geom), uv, x, 0.8, B, 2.0)
    assert np.all(R2[:2, 2:] == 0) and np.all(R2[2:4, 4:] == 0)
    assert np.all(np.diag(R2) <= 0.64 + 4.0 + 1e-9)
    full = H2[:, :3] @ B @ H2[:, :3].T
    k = int(np.argmin(np.diag(full)))
    if full[k, k] < 4.0:  # an uncapped row keeps its spread
        assert np.isclose(R2[k, k], full[k, k] + 0.64)


def test_joint_association_costs_match_a_per_choice_solve():
    from itertools import product

    from sensorimotor.tracking.manager import _tuple_costs

    rng = np.random.default_rng(32)
    for K in (1, 2, 3):
        A = rng.normal(size=(2 * K, 2 * K))
        S = A @ A.T + np.eye(2 * K)
        resid = [rng.normal(0, 2.0, (int(rng.integers(0, 4)), 2)) for _ in range(K)]
        nis = [np.array([d @ np.linalg.solve(S[2 * k:2 * k + 2, 2 * k:2 * k + 2], d)
                         for d in r]) for k, r in enumerate(resid)]
        gate = 9.2
        scored = _tuple_costs(S, resid, nis, gate, limit=1000)
        expect = []
        for tup in product(*[[-1] + [j for j in range(len(n)) if n[j] <= gate]
                             for n in nis]):
            sel = [k for k, c in enumerate(tup) if c >= 0]
            cost = gate * (K - len(sel))
            if sel:
                idx = np.ravel([(2 * k, 2 * k + 1) for k in sel])
                d = np.concatenate([resid[k][tup[k]] for k in sel])
                cost += d @ np.linalg.solve(S[np.ix_(idx, idx)], d)
            expect.append((cost, tup))
        assert sorted(t for _, t in scored) == sorted(t for _, t in expect)
        got = dict((t, c) for c, t in scored)
        for c, t in expect:
            assert np.isclose(got[t], c, rtol=1e-9)
        assert [c for c, _ in scored] == sorted(c for c, _ in scored)
    assert _tuple_costs(np.eye(4), [np.zeros((20, 2))] * 2, [np.zeros(20)] * 2, 9.2,
                        limit=256) is None  # 21 x 21 choices: too many


def test_association_falls_back_per_camera_when_one_trajectory_has_too_many_choices():
    # two trajectories; the second has 20 detections in its gate in each of two cameras
    # (441 camera tuples, over the joint search's limit): both must still get detections
    rng = np.random.default_rng(33)
    rig = sd.dart_rig(2, rng)
    m = TrajectoryManager(rig, BOARD)
    a, b = np.array([0.15, 0.3, 1.6]), np.array([-0.1, 0.35, 1.4])
    for p in (a, b):
        m._spawn(0.0, p, np.eye(3) * 1e-6)
    for tr in m.tracks:
        tr.confirmed = True
    xy = []
    for c in range(2):
        uv = [rig.project(c, a[None])[0]]
        uv += list(rig.project(c, b[None])[0] + rng.normal(0.0, 0.3, (20, 2)))
        xy.append(m._normalize(c, np.array(uv)))
    assigned, free = m._associate(xy)
    ta, tb = (tr.id for tr in m.tracks)
    assert assigned[ta] == {0: 0, 1: 0}
    assert set(assigned[tb]) == {0, 1} and all(k >= 1 for k in assigned[tb].values())
    assert [int((~f).sum()) for f in free] == [2, 2]


@pytest.mark.parametrize("seed", [0, 2, 3])
def test_a_ghost_on_a_static_object_does_not_keep_the_dart_from_its_own_trajectory(seed):
    """The dart's first detection in camera 0 pairs best with a static object in camera 1
    (one lies on the other's viewline): the first trajectory is a slow ghost that takes the
    dart's camera-0 detection every frame. The dart's own pair must still start its
    trajectory within a few frames (it took 25-67 frames when slow trajectories kept their
    detections from starting one)."""
    rng = np.random.default_rng(seed)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    t_hit, hit = sd.impact_truth(th, BOARD)
    times = th.t0 + np.arange(0.0, t_hit - th.t0 - 0.01, 0.005)
    com, _, _ = sd.flight(th, times)
    c0 = rig.cam2world[0][:3, 3]
    clutter = rig.project(1, (c0 + 0.6 * (com[0] - c0))[None])  # on camera 0's first ray
    m = TrajectoryManager(rig, BOARD, kf.FilterOptions(), ManagerOptions())
    first = None
    for k, t in enumerate(times):
        uv0 = rig.project(0, com[k:k + 1])
        uv1 = rig.project(1, com[k:k + 1]) + 1.5  # another body point in the second view
        res = m.step(float(t), [CameraObservation(uv0),
                                CameraObservation(np.vstack([uv1, clutter]))])
        if first is None and any(tr.confirmed and np.linalg.norm(tr.x[:3] - com[k]) < 0.05
                                 for tr in res.tracks):
            first = k
    assert first is not None and first <= 10
    assert res.primary is not None and np.linalg.norm(res.primary.impact.hit_world - hit) < 0.005


def test_static_pixels_are_learned_and_dropped_moving_ones_never():
    from sensorimotor.tracking.manager import _StaticPixels
    rng = np.random.default_rng(4)
    sp = _StaticPixels(sightings=5, radius_px=1.5, gap_s=0.1)
    kept = []
    for k in range(10):
        t = 0.005 * k
        still = np.array([100.0, 200.0]) + rng.normal(0, 0.3, 2)
        moving = np.array([300.0 + 4.0 * k, 50.0 + 2.0 * k])  # a dart: pixels a frame
        kept.append(sp.keep(np.array([still, moving]), t).tolist())
    assert kept[:5] == [[True, True]] * 5  # five sightings make it static ...
    assert kept[5:] == [[False, True]] * 5  # ... and from then on it is dropped
    # sightings further apart than gap_s start over
    sp = _StaticPixels(sightings=3, radius_px=1.5, gap_s=0.1)
    out = [sp.keep(np.array([[10.0, 10.0]]), t)[0] for t in (0.0, 0.2, 0.4, 0.6)]
    assert all(out) and not sp.static
    assert sp.keep(np.zeros((0, 2)), 0.7).shape == (0,)


def test_a_static_object_seen_by_both_cameras_keeps_no_trajectory():
    """A dart-coloured object lying still in front of both cameras triangulates to a
    static point: its trajectory (slow, its gates growing) is dropped once the object's
    pixels are known static, no new one starts there, and the dart thrown past it is
    tracked."""
    rng = np.random.default_rng(2)
    rig = sd.dart_rig(2, rng)
    th = _throw(rng)
    t_hit, hit = sd.impact_truth(th, BOARD)
    times = th.t0 + np.arange(-0.1, t_hit - th.t0 - 0.01, 0.005)  # 20 frames before it
    com, _, _ = sd.flight(th, np.maximum(times, th.t0))
    still = np.array([0.15, 0.25, 1.2])  # in front of the board, seen by both cameras
    px = [rig.project(c, still[None]) for c in range(2)]
    assert all(np.all(np.isfinite(p)) for p in px)
    m = TrajectoryManager(rig, BOARD, kf.FilterOptions(), ManagerOptions())
    on_still = []
    for k, t in enumerate(times):
        row = [CameraObservation(px[c] if t < th.t0 else
                                 np.vstack([px[c], rig.project(c, com[k:k + 1])]))
               for c in range(2)]
        res = m.step(float(t), row)
        on_still.append(any(np.linalg.norm(tr.x[:3] - still) < 0.05 for tr in res.tracks))
    assert any(on_still[:5])  # a trajectory starts on it at first ...
    assert not any(on_still[10:])  # ... and is gone once its pixels are known static
    assert res.primary is not None and np.linalg.norm(res.primary.impact.hit_world - hit) < 0.005
