"""End to end on rendered throws; the command line; bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorimotor.cli import main
from sensorimotor.errors import InputError
from sensorimotor.sim import darts as sd
from sensorimotor.tracking import kalman as kf
from sensorimotor.tracking.io import FolderSource, load_board, load_timestamps
from sensorimotor.tracking.pipeline import FrameSet, Tracker, TrackerOptions
from sensorimotor.tracking.segment import SegmentOptions, detect_darts


@pytest.fixture(scope="module")
def rendered():
    rng = np.random.default_rng(11)
    return sd.simulate_throws(rng, n_cameras=2, clutter=2)


def test_rendered_detections_near_the_tail(rendered):
    seq = rendered
    opt = SegmentOptions(bayer_pattern=seq.options.bayer_pattern)
    errs = []
    for k in range(0, len(seq.frames), 4):
        raw = seq.frames[k][0]
        if raw is None:
            continue
        truth = seq.scene.rig.project(0, seq.darts[0].tail[k:k + 1])[0]
        if not seq.scene.rig.cameras[0].in_image(truth[None], 10)[0] or \
                seq.darts[0].throw.t0 > seq.times[k, 0]:
            continue
        det = detect_darts(raw, opt)
        assert len(det) >= 1
        errs.append(np.min(np.linalg.norm(det.uv - truth, axis=1)))
    assert len(errs) > 5
    assert np.median(errs) < 2.0


@pytest.mark.parametrize("roi", [True, False])
def test_rendered_throw_hit_within_3_cm(rendered, roi):
    seq = rendered
    tracker = Tracker(seq.scene.rig, seq.scene.board, TrackerOptions(
        segment=SegmentOptions(bayer_pattern=seq.options.bayer_pattern), roi=roi))
    preds = tracker.run(FrameSet(seq.times[k], tuple(seq.frames[k]))
                        for k in range(len(seq.frames)))
    t_hit = seq.darts[0].t_impact
    good = [p for p in preds if p.impact and p.t <= t_hit - 0.05]
    assert good
    err = np.linalg.norm(good[-1].impact.hit_board - seq.darts[0].hit_board)
    assert err < 0.03
    assert "hit" in good[-1].describe()
    json.dumps(good[-1].to_dict())


def test_unsynchronised_cameras_still_track():
    rng = np.random.default_rng(12)
    scene = sd.make_scene(rng, 2, sd.RenderOptions())
    th = sd.sample_throw(rng, sd.ThrowOptions(), scene.board)
    opts = sd.RenderOptions(camera_offset_s=(0.0, 0.0021))
    seq = sd.simulate_sequence(rng, scene, [th], opts, render=False)
    obs = sd.analytic_observations(rng, seq)
    from sensorimotor.tracking.manager import TrajectoryManager

    m = TrajectoryManager(scene.rig, scene.board)
    last = None
    for k, row in enumerate(obs):
        for c in np.argsort(seq.times[k]):
            if np.isfinite(seq.times[k, c]):
                res = m.step(float(seq.times[k, c]), [row[i] if i == c else None
                                                      for i in range(2)])
                if res.primary is not None:
                    last = res.primary
    assert last is not None
    assert np.linalg.norm(last.impact.hit_board - seq.darts[0].hit_board) < 0.02


def test_tracker_no_frames_and_wrong_count():
    rig = sd.dart_rig(2)
    tr = Tracker(rig, sd.dart_board())
    pred = tr.step(FrameSet(np.array([np.nan, np.nan]), (None, None)))
    assert not pred.impact and pred.skipped
    with pytest.raises(ValueError, match="frames"):
        tr.step(FrameSet(np.array([0.0]), (None,)))


def test_cli_sim_and_track(tmp_path, capsys):
    out = tmp_path / "seq"
    assert main(["sim", "throw", "--out", str(out), "--seed", "3", "--fps", "150"]) == 0
    for name in ("rig.yaml", "board.yaml", "timestamps.csv", "truth.json", "cam0", "cam1"):
        assert (out / name).exists()
    assert main(["sim", "throw", "--out", str(out)]) == 2  # no overwrite without --force
    assert "--force" in capsys.readouterr().err
    truth = json.loads((out / "truth.json").read_text())["darts"][0]["hit_board"]
    capsys.readouterr()
    code = main(["track", "--rig", str(out / "rig.yaml"), "--board", str(out / "board.yaml"),
                 "--cam", str(out / "cam0"), str(out / "cam1"), "--json"])
    assert code == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.splitlines()]
    times = load_timestamps(out / "timestamps.csv", 2)
    assert len(lines) == times.shape[0]  # one prediction per frame
    hits = [ln["impact"]["hit_board"] for ln in lines if "hit_board" in ln["impact"]]
    assert hits and np.linalg.norm(np.array(hits[-1]) - truth) < 0.03


def test_cli_udp(tmp_path):
    import socket

    out = tmp_path / "seq"
    main(["sim", "throw", "--out", str(out), "--seed", "4", "--fps", "100"])
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(5)
    port = sock.getsockname()[1]
    code = main(["track", "--rig", str(out / "rig.yaml"), "--board", str(out / "board.yaml"),
                 "--cam", str(out / "cam0"), str(out / "cam1"), "--udp", str(port)])
    assert code == 0
    msg = json.loads(sock.recv(65536))
    assert "impact" in msg and "t" in msg
    sock.close()


def test_bad_files(tmp_path, capsys):
    out = tmp_path / "seq"
    main(["sim", "throw", "--out", str(out), "--seed", "5", "--fps", "100"])
    base = ["track", "--rig", str(out / "rig.yaml"), "--board", str(out / "board.yaml"),
            "--cam", str(out / "cam0"), str(out / "cam1")]
    bad_rig = tmp_path / "bad_rig.yaml"
    bad_rig.write_text("cameras: [1, 2\n")
    bad_board = tmp_path / "bad_board.yaml"
    bad_board.write_text("point: [0, 0]\nnormal: [0, 0, 1]\nup: [0, 1, 0]\n")
    no_up = tmp_path / "no_up.yaml"
    no_up.write_text("point: [0, 0, 0]\nnormal: [0, 0, 1]\n")
    nan_board = tmp_path / "nan.yaml"
    nan_board.write_text("point: [0, .nan, 0]\nnormal: [0, 0, 1]\nup: [0, 1, 0]\n")
    order = tmp_path / "ts.csv"
    order.write_text("0.0\n0.01\n0.005\n")
    dup = tmp_path / "dup.csv"
    dup.write_text("0.0 0.0\n0.01 0.01\n0.01 0.01\n")
    cases = [
        (["--rig", str(bad_rig)], "bad_rig"),
        (["--board", str(bad_board)], "bad_board"),
        (["--board", str(no_up)], "missing up"),
        (["--board", str(nan_board)], "nan.yaml"),
        (["--timestamps", str(order)], "out of order"),
        (["--timestamps", str(dup)], "duplicate"),
        (["--cam", str(out / "cam0")], "--cam"),
        (["--cam", str(tmp_path / "nowhere"), str(out / "cam1")], "nowhere"),
        (["--udp", "host:notaport"], "--udp"),
    ]
    for extra, needle in cases:
        args = list(base)
        for i in range(0, len(extra)):
            if extra[i].startswith("--") and extra[i] in args:
                j = args.index(extra[i])
                # drop the old value(s) of this option
                k = j + 1
                while k < len(args) and not args[k].startswith("--"):
                    k += 1
                del args[j:k]
        args += extra
        capsys.readouterr()
        assert main(args) == 2, extra
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err, (extra, err)


def test_io_helpers(tmp_path):
    p = tmp_path / "b.json"
    p.write_text(json.dumps({"point": [0, 0, 0], "normal": [0, 0, 2], "up": [0, 1, 0.1],
                             "gravity": [0, -9.8, 0]}))
    board, g = load_board(p)
    assert np.allclose(board.normal, [0, 0, 1]) and abs(board.up @ board.normal) < 1e-12
    assert np.allclose(g, [0, -9.8, 0])
    ts = tmp_path / "t.csv"
    ts.write_text("# comment\nframe,a,b\n0,0.0,0.001\n1,nan,0.006\n2,0.01,0.011\n")
    t = load_timestamps(ts, 2)
    assert t.shape == (3, 2) and np.isnan(t[1, 0])
    with pytest.raises(ValueError, match="columns"):
        load_timestamps(ts, 4)
    folder = tmp_path / "empty"
    folder.mkdir()
    with pytest.raises(ValueError, match="no image files"):
        FolderSource([folder], np.zeros((1, 1)))


def test_video_source(tmp_path):
    import cv2

    path = tmp_path / "cam0.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 100.0, (64, 48))
    if not writer.isOpened():
        pytest.skip("no video writer available")
    for k in range(5):
        frame = np.full((48, 64, 3), 120, np.uint8)
        cv2.circle(frame, (10 + 8 * k, 24), 5, (25, 95, 235), -1)
        writer.write(frame)
    writer.release()
    src = FolderSource([path])
    sets = list(src)
    assert len(sets) == 5
    np.testing.assert_allclose(sets[1].times - sets[0].times, [0.01])
    det = detect_darts(sets[2].images[0])
    assert len(det) == 1 and abs(det.uv[0, 0] - 26) < 1.5


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet="0123456789.,-+eEnaif# :[]{}\n", max_size=200))
def test_fuzzed_board_and_timestamp_files(tmp_path, text):
    p = tmp_path / "f.yaml"
    p.write_text(text)
    for load in (lambda: load_board(p), lambda: load_timestamps(p, 2)):
        try:
            load()
        except InputError as exc:
            assert str(p) in str(exc)


def test_gate_windows_find_what_the_whole_frame_finds_in_the_gate(rendered):
    """The default window is the gate ellipse's bounding box plus the pixels a box count
    needs: every whole-frame detection the per-camera gate accepts is found in the window
    at the same pixel (raw Bayer frames: demosaicing has its own border)."""
    seq = rendered
    opt = TrackerOptions(segment=SegmentOptions(bayer_pattern=seq.options.bayer_pattern))
    tracker = Tracker(seq.scene.rig, seq.scene.board, opt)
    gate = kf.gate_threshold(2, opt.filter.gate_probability)
    assert opt.window_sigma == pytest.approx(np.sqrt(gate))
    checked = found = 0
    for k in range(len(seq.frames)):
        fs = FrameSet(seq.times[k], tuple(seq.frames[k]))
        if tracker.manager.tracks and np.isfinite(fs.times[0]):
            t = float(fs.times[0])
            boxes = tracker._windows(t, 0)
            m = tracker.manager
            whole = detect_darts(fs.images[0], opt.segment)
            for tr in m.tracks:
                if tr.id not in boxes:  # predicted behind the camera
                    continue
                u0, v0, u1, v1 = boxes[tr.id]
                x, P, _ = kf.predict(tr.x, tr.P, t - tr.t, m.g, m.fopt.accel_noise)
                _, H, R = kf.pinhole_rows([m.geom[0]], np.zeros((1, 2)), x,
                                          m.fopt.pixel_sigma_px,
                                          kf.body_covariance(x, m.fopt), m.fopt.body_cap_px)
                S = H @ P @ H.T + R
                uv = seq.scene.rig.cameras[0].project((m.geom[0].R @ x[:3] + m.geom[0].t)[None])[0]
                w, h = seq.scene.rig.cameras[0].image_size
                # the gate ellipse's extreme points lie a margin inside the window
                half = opt.window_sigma * np.sqrt(np.diag(S)) + opt.window_margin_px
                if np.all(half < (w / 4, h / 4)):
                    assert u0 <= uv[0] - half[0] + 1 and uv[0] + half[0] <= u1
                    assert v0 <= uv[1] - half[1] + 1 and uv[1] + half[1] <= v1
                    checked += 1
                local = detect_darts(fs.images[0], opt.segment, roi=(u0, v0, u1, v1))
                for d in whole.uv:
                    r = d - uv
                    if r @ np.linalg.solve(S, r) <= gate:
                        assert np.min(np.linalg.norm(local.uv - d, axis=1)) < 1e-9
                        found += 1
        pred = tracker.step(fs)
        if np.isfinite(fs.times).any():
            tm = pred.timing
            assert tm is not None and tm.segment_s > 0 and tm.manager_s > 0
            assert tm.total_s == pytest.approx(tm.segment_s + tm.manager_s)
            assert "timing_ms" in pred.to_dict()
    assert checked > 10 and found > 10


def test_gate_window_options_are_checked_and_none_derives_them():
    assert TrackerOptions(roi_sigma=3.0, roi_margin_px=0.0).window_sigma == 3.0
    assert TrackerOptions(segment=SegmentOptions(box_px=7)).window_margin_px == 5.0
    no_gate = TrackerOptions(filter=kf.FilterOptions(gate_probability=1.0))
    assert np.isinf(no_gate.window_sigma)
    for bad in ({"roi_sigma": 0.0}, {"roi_margin_px": -1.0}, {"roi_sigma": float("nan")}):
        with pytest.raises(ValueError, match="roi_sigma"):
            TrackerOptions(**bad)
