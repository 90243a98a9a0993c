"""The look past a tip (:func:`_plug_beyond`) and the trace's length on the mask, compiled,
give what their NumPy and OpenCV code gave, bit for bit: the table's plane
and residual (:func:`_residual_to_plane`), the thresholded and closed runs
(:func:`_closed_runs`, :func:`_plug_run`), the mask near the patch (:func:`_cable_near`),
the side's length (:func:`_on_mask_length`), the runs at a tip that a connector's run
starts from (:func:`_tip_runs`), the bilinear colour samples (:func:`_remap_colour`,
OpenCV 5's remap), the plug's far face (:func:`_plug_end`) and the samples and cues a
connector is found from (:func:`_stretch_cues`); and the mask padded once for the start
search and the traces (:func:`_mask_grid`) and the table's median colour read in place
give what a mask padded per call and a copy gave."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import sensorimotor.cable.grasp as grasp
from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import (
    _SIDE_STEPS,
    _axis_runs,
    _bilinear_colour,
    _bridge_gaps,
    _cable_near,
    _centres_colours,
    _closed_runs,
    _connector_cues,
    _patch_grid,
    _plane_design,
    _plane_distance,
    _plane_fit,
    _plane_ramps,
    _plug_columns,
    _plug_end,
    _plug_run,
    _remap_colour,
    _remap_colour_opencv,
    _share,
    _stretch_cues,
    _table_residual,
    _tip_run,
    _tip_runs,
)
from sensorimotor.cable.trace import _Mask, _side_length, cross_sections, median
from sensorimotor.sim.cables import simulate_cable_scene


def _side_length_python(m: _Mask, points: np.ndarray, x0: float, y0: float) -> float:
    """:func:`_side_length` as it was, a mask read per point from Python."""
    total, px, py = 0.0, x0, y0
    last = len(points) - 1
    for k, (x, y) in enumerate(np.asarray(points, dtype=np.float64).tolist()):
        if k == last or m.at(x, y):
            total += math.hypot(x - px, y - py)
        px, py = x, y
    return total


def _plane_fit_arrays(values: np.ndarray, design: np.ndarray) -> np.ndarray:
    """:func:`_plane_fit` as it was, its sums in 3x3 arrays."""
    n = values.shape[0]
    keep = np.ones(n, dtype=bool)
    coef = np.zeros((3, 3))
    for rnd in range(2):
        g = np.zeros((3, 3))
        r = np.zeros((3, 3))
        for i in range(n):
            if keep[i]:
                for p in range(3):
                    for q in range(3):
                        g[p, q] += design[i, p] * design[i, q]
                        r[p, q] += design[i, p] * float(values[i, q])
        coef = np.linalg.solve(g, r)
        if rnd == 1:
            break
        res = np.abs(values - design @ coef).max(axis=1)
        keep = res <= 3.0 * (np.median(res) + 0.5)
    return coef


def _table_residual_arrays(patch: np.ndarray, row: int, cable: np.ndarray | None,
                           flat: np.ndarray, design: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`_table_residual` as it was, by NumPy around the kernels."""
    n_a, n_l = patch.shape[:2]
    if cable is not None:
        on_cable = np.ascontiguousarray(cable).reshape(-1).take(flat)
        n_table = flat.size - np.count_nonzero(on_cable)
        if 0.25 * flat.size <= n_table < flat.size:
            idx = np.flatnonzero(~on_cable)
            flat, design = flat.take(idx), design.take(idx, axis=0)
    values = np.ascontiguousarray(patch).reshape(n_a * n_l, -1).take(flat, axis=0)
    coef = _plane_fit(values, design)
    ramp_a, ramp_l = _plane_ramps(n_a, n_l)
    dist = _plane_distance(np.ascontiguousarray(patch), coef.astype(np.float32), ramp_a, ramp_l)
    table = coef[0] + (row / n_a) * coef[1]
    return dist, table, float(median(dist.reshape(-1).take(flat)))


def _plug_run_python(dist: np.ndarray, centre: int, cable: np.ndarray | None, low: float,
                     high: float, gap: int, least: float, seam: int, shortest: float
                     ) -> tuple:
    """The threshold loop of :func:`_plug_beyond` as it was (OpenCV's closing)."""
    ran_out = found = False
    lo_all = hi_all = None
    best = n_runs = 0
    for again, threshold in enumerate((low, high)):
        if again and threshold <= low:
            break
        on = cv2.morphologyEx((dist > threshold).view(np.uint8), cv2.MORPH_CLOSE,
                              np.ones((gap, 1), np.uint8))
        lo_all, hi_all = _axis_runs(on, centre, least)
        best, n_runs = _plug_columns(lo_all, seam)
        span = float(best) if n_runs else 0.0
        ran_out = ran_out or (span >= shortest and best == len(lo_all))
        if span >= shortest and best < len(lo_all) and not (
                again and _share(cable[centre, best - n_runs:best]) > 0.25):
            found = True
            break
    return found, ran_out, best, n_runs, lo_all, hi_all


def _patch_dist(rng: np.random.Generator, n_a: int, n_l: int, centre: int) -> np.ndarray:
    """A residual patch: the table's noise, a plug-like bright run along the axis of
    random length and width, and a few strays."""
    dist = rng.gamma(2.0, 2.0, (n_a, n_l)).astype(np.float32)
    half = int(rng.integers(2, max(3, centre - 1)))
    length = int(rng.integers(3, n_l + 1))
    dist[centre - half:centre + half + 1, :length] += np.float32(rng.uniform(10, 60))
    gaps = rng.random((n_a, n_l)) < 0.1  # a ridge as light as the table, here and there
    dist[gaps] = np.float32(0.5)
    return dist


def test_side_length_compiled_equals_the_python_loop() -> None:
    rng = np.random.default_rng(3)
    mask = np.zeros((120, 160), bool)
    cv2.circle(mask.view(np.uint8), (80, 60), 40, 1, thickness=9)
    m = _Mask(mask, 12)
    for _ in range(200):
        n = int(rng.integers(0, 40))
        x0, y0 = rng.uniform(0, 160), rng.uniform(0, 120)
        steps = rng.normal(0.0, 4.0, (n, 2))
        points = np.array([x0, y0]) + np.cumsum(steps, axis=0)
        got = _side_length(m, points, x0, y0)
        assert got == _side_length_python(m, points, x0, y0)
    # a list of points, and none
    assert _side_length(m, [(120.0, 60.0), (121.0, 60.0)], 119.0, 60.0) == 2.0
    assert _side_length(m, np.zeros((0, 2)), 1.0, 1.0) == 0.0


def test_plane_fit_scalar_sums_equal_the_array_sums() -> None:
    rng = np.random.default_rng(4)
    for n_a, n_l in ((21, 30), (41, 61), (9, 12)):
        flat, design = _plane_design(n_a, n_l, True)
        for _ in range(20):
            patch = rng.integers(0, 256, (n_a * n_l, 3)).astype(np.uint8)
            values = patch.take(flat, axis=0)
            got = _plane_fit(values, np.ascontiguousarray(design))
            # the solve differs from LAPACK's by rounding: the sums fixed the planes
            np.testing.assert_allclose(got, _plane_fit_arrays(values, design), rtol=1e-9,
                                       atol=1e-9)


@pytest.mark.parametrize("far", [True, False])
def test_table_residual_compiled_equals_its_numpy_path(far: bool) -> None:
    rng = np.random.default_rng(5)
    for trial in range(60):
        n_a, n_l = int(rng.integers(7, 45)), int(rng.integers(8, 70))
        base = rng.uniform(30, 200, 3)
        ramp = rng.normal(0, 0.3, (2, 3))
        ii, jj = np.mgrid[:n_a, :n_l]
        patch = base + ii[..., None] * ramp[0] + jj[..., None] * ramp[1] \
            + rng.normal(0, 3, (n_a, n_l, 3))
        patch[n_a // 3:n_a // 2, : n_l // 2] += 60  # a plug on the axis
        patch = np.clip(patch, 0, 255).astype(np.uint8)
        cable = None
        if trial % 3:
            cable = np.zeros((n_a, n_l), bool)
            cable[: int(rng.integers(0, n_a)), : int(rng.integers(0, n_l))] = True
        row = int(rng.integers(0, n_a))
        got = _table_residual(patch, row, cable, far)
        flat, design = _plane_design(n_a, n_l, far)
        want = _table_residual_arrays(patch, row, cable, flat, design)
        assert np.array_equal(got[0], want[0])
        assert np.array_equal(got[1], want[1])
        assert got[2] == want[2]
    # a float patch too
    patch32 = patch.astype(np.float32)
    np.testing.assert_array_equal(_table_residual(patch32, 0, None, far)[0],
                                  _table_residual(patch, 0, None, far)[0])
    flat, design = _plane_design(*patch32.shape[:2], far)
    got, want = _table_residual(patch32, 3, cable, far), \
        _table_residual_arrays(patch32, 3, cable, flat, design)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert got[2] == want[2]


def test_closed_runs_equal_opencvs_closing_and_the_runs() -> None:
    rng = np.random.default_rng(6)
    for _ in range(300):
        n_a, n_l = 2 * int(rng.integers(4, 20)) + 1, int(rng.integers(5, 70))
        centre = n_a // 2
        dist = _patch_dist(rng, n_a, n_l, centre)
        gap = 2 * int(rng.integers(1, 5)) + 1
        # a threshold on a float32 value of the patch and one a hair below it: NumPy 2
        # compares a float32 array with a Python float in float32
        t = float(dist[centre, 0]) - (1e-9 if rng.random() < 0.5 else 0.0)
        least = float(rng.uniform(1.0, 8.0))
        on = cv2.morphologyEx((dist > t).view(np.uint8), cv2.MORPH_CLOSE,
                              np.ones((gap, 1), np.uint8))
        want = _axis_runs(on, centre, least)
        got = _closed_runs(dist, t, gap, centre, least)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_plug_run_equals_the_threshold_loop() -> None:
    rng = np.random.default_rng(7)
    outcomes = set()
    for trial in range(400):
        n_a, n_l = 2 * int(rng.integers(4, 16)) + 1, int(rng.integers(6, 60))
        centre = n_a // 2
        dist = _patch_dist(rng, n_a, n_l, centre)
        cable = rng.random((n_a, n_l)) < rng.uniform(0.0, 0.6) if trial % 2 else None
        low = float(rng.uniform(2.0, 20.0))
        high = float(rng.uniform(0.0, 40.0)) if cable is not None else 0.0
        gap, seam = 2 * int(rng.integers(1, 4)) + 1, int(rng.integers(3, 8))
        least, shortest = float(rng.uniform(1.0, 6.0)), float(rng.uniform(2.0, 15.0))
        want = _plug_run_python(dist, centre, cable, low, high, gap, least, seam, shortest)
        got = _plug_run(dist, centre, cable if cable is not None else np.zeros((1, 1), bool),
                        low, high, gap, least, seam, shortest)
        assert got[:4] == want[:4]
        assert np.array_equal(got[4], want[4]) and np.array_equal(got[5], want[5])
        outcomes.add(want[:2])
    # found and not, and runs on to the patch's end: every way out of the loop taken
    assert {(True, False), (False, True), (False, False)} <= outcomes


def test_cable_near_equals_opencvs_nearest_remap_and_dilation() -> None:
    rng = np.random.default_rng(8)
    mask = np.zeros((480, 640), np.uint8)
    for _ in range(30):
        cv2.line(mask, tuple(int(v) for v in rng.integers(0, 640, 2)),
                 tuple(int(v) for v in rng.integers(0, 480, 2)), 1,
                 thickness=int(rng.integers(1, 12)))
    for _ in range(100):
        angle = rng.uniform(0, 2 * math.pi)
        ax, ay = math.cos(angle), math.sin(angle)
        tx, ty = rng.uniform(60, 580), rng.uniform(60, 420)
        half, below, length = (int(v) for v in rng.integers(3, 30, 3))
        mx, my, inside = _patch_grid(tx, ty, ax, ay, length, half, 640, 480, below)
        if not inside:
            continue
        want = cv2.dilate(cv2.remap(mask, mx, my, cv2.INTER_NEAREST),
                          np.ones((5, 5), np.uint8)).astype(bool)
        assert np.array_equal(_cable_near(mask, mx, my), want)
    # grid points half way between pixels round half to even, as OpenCV's
    mx = np.array([[0.5, 1.5, 2.5, 3.5]], np.float32)
    my = np.full_like(mx, 0.0)
    row = np.array([[1, 0, 0, 0, 1]], np.uint8)
    got = _cable_near(np.vstack([row, row]), mx, my)
    assert got.tolist() == cv2.dilate(cv2.remap(np.vstack([row, row]), mx, my,
                                                cv2.INTER_NEAREST),
                                      np.ones((5, 5), np.uint8)).astype(bool).tolist()


def _tip_runs_python(flag: np.ndarray, wide: np.ndarray, ok: np.ndarray,
                     coloured: np.ndarray, s: np.ndarray, width: np.ndarray, window: int,
                     shortest: float, longest: float, gap: int, short: float) -> tuple:
    """The start of :func:`_connector_run` as it was, from Python."""
    first, last, reaches = _tip_run(flag, s, window, shortest, longest)
    if last == first and not reaches:
        f_first, f_last, _ = _tip_run(flag, s, window, shortest, longest, width)
        if f_last > f_first and _share(wide[f_first:f_last]) > 0.5:
            first, last = f_first, f_last
    bridged = _bridge_gaps(wide & ok, coloured, gap)
    w_first, w_last, _ = _tip_run(bridged, s, window, shortest, longest)
    least = shortest
    if last == first and w_last == w_first:
        b_first, b_last, _ = _tip_run(wide & coloured & ok, s, window, short, longest)
        if b_last > b_first:
            first, last, least = b_first, b_last, short
    return first, last, reaches, w_first, w_last, least


def test_tip_runs_compiled_equal_the_calls_from_python() -> None:
    rng = np.random.default_rng(9)
    kinds = set()
    for _ in range(2000):
        n = int(rng.integers(4, 60))
        s = np.cumsum(rng.uniform(0.8, 1.2, n)) - 1.0
        plug = int(rng.integers(0, n))
        wide = np.zeros(n, bool)
        wide[:plug] = rng.random(plug) < 0.9
        coloured = np.zeros(n, bool)
        coloured[: int(rng.integers(0, n))] = True
        coloured ^= rng.random(n) < 0.1
        ok = rng.random(n) < 0.95
        flag = wide | (coloured & (rng.random(n) < 0.7))
        width = np.concatenate([np.linspace(2.0, 12.0, int(rng.integers(1, 6))),
                                np.full(n, 12.0)])[:n] + rng.normal(0, 0.3, n)
        window, gap = int(rng.integers(3, 10)), int(rng.integers(3, 8))
        shortest = float(rng.uniform(3.0, 12.0))
        short, longest = 0.75 * shortest, float(rng.uniform(20.0, 60.0))
        want = _tip_runs_python(flag, wide, ok, coloured, s, width, window, shortest,
                                longest, gap, short)
        got = _tip_runs(flag, wide, ok, coloured, s, width, window, shortest, longest, gap,
                        short)
        assert got == want
        kinds.add((want[1] > want[0], want[2], want[4] > want[3], want[5] == short))
    assert len(kinds) >= 6  # runs found and not, too long, bridged, short plugs


def _float_remap() -> bool:
    """Whether this OpenCV's bilinear remap interpolates in float32 with fused
    multiply-adds, the arithmetic :func:`_remap_colour` reproduces (OpenCV 5's; the
    fixed-point weights of earlier versions differ by a grey level here and there)."""
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (16, 16, 3)).astype(np.uint8)
    pts = rng.uniform(-2.0, 18.0, (4000, 2))
    return np.array_equal(_remap_colour(image, pts)[0], _remap_colour_opencv(image, pts))


FLOAT_REMAP = _float_remap()
needs_float_remap = pytest.mark.skipif(
    not FLOAT_REMAP, reason=f"OpenCV {cv2.__version__}'s remap interpolates in fixed point, "
    "not in float32 as _remap_colour (OpenCV 5's arithmetic)")


def test_remap_colour_is_within_a_grey_level_of_opencvs_remap() -> None:
    # (whichever OpenCV: its 4.x fixed-point weights differ from the float ones by at most
    # half a level before rounding)
    rng = np.random.default_rng(15)
    image = cv2.GaussianBlur(rng.integers(0, 256, (120, 160, 3)).astype(np.uint8), (0, 0), 1.0)
    pts = np.column_stack([rng.uniform(-6, 166, 20000), rng.uniform(-6, 126, 20000)])
    got, done = _remap_colour(image, pts)
    assert done
    assert np.abs(got - _remap_colour_opencv(image, pts)).max() <= 1.0


@needs_float_remap
def test_remap_colour_equals_opencvs_bilinear_remap() -> None:
    rng = np.random.default_rng(10)
    for sigma in (0.8, 2.0):
        image = cv2.GaussianBlur(rng.integers(0, 256, (120, 160, 3)).astype(np.uint8),
                                 (0, 0), sigma)
        pts = np.column_stack([rng.uniform(-6, 166, 20000), rng.uniform(-6, 126, 20000)])
        pts[::7] = np.round(pts[::7])  # whole pixels, on the border and past it too
        pts[::11] += 0.5
        got, done = _remap_colour(image, pts)
        assert done
        np.testing.assert_array_equal(got, _remap_colour_opencv(image, pts))
    # NaN or far out: left to OpenCV
    bad = np.array([[np.nan, 3.0], [2e7, 1.0]])
    assert not _remap_colour(image, bad[:1])[1] and not _remap_colour(image, bad[1:])[1]
    np.testing.assert_array_equal(_bilinear_colour(image, bad),
                                  _remap_colour_opencv(image, bad))


def _plug_face_numpy(image: np.ndarray, end: np.ndarray, axis: np.ndarray,
                     plug_colours: np.ndarray, table: np.ndarray, width: float,
                     min_contrast: float) -> np.ndarray:
    """:func:`_plug_face` as it was in NumPy, sampled by OpenCV."""
    if len(plug_colours) < 3:
        return end
    plug = median(plug_colours, axis=0)
    if np.max(np.abs(plug - table)) < min_contrast:
        return end
    t = np.arange(0.0, max(4.0, width) + 0.5, 0.5)
    cols = _remap_colour_opencv(image, end + t[:, None] * axis)
    d_plug = np.abs(cols - plug).max(axis=1)
    off = np.abs(cols - table).max(axis=1)
    beyond = float(np.max(np.abs(cols[-1] - plug)))
    if beyond >= 0.5 * min_contrast:
        off = np.minimum(off, 0.5 * beyond)
    k = int((d_plug >= off).argmax())
    if k <= 1:
        return end
    g0, g1 = off[k - 1] - d_plug[k - 1], off[k] - d_plug[k]
    f = g0 / (g0 - g1) if g0 != g1 else 0.0
    return end + (t[k - 1] + f * (t[k] - t[k - 1])) * axis


def _plug_end_numpy(image: np.ndarray, end: np.ndarray, axis: np.ndarray, width: np.ndarray,
                    colour: np.ndarray, ok: np.ndarray, first: int, last: int,
                    cable_width_px: float, step: float) -> np.ndarray:
    """The far face of :func:`_find_connector` as it was in NumPy (:func:`_plug_end`)."""
    plug_w = float(median(width[first:last][ok[first:last]])) if ok[first:last].any() \
        else cable_width_px
    nrm = np.array([-axis[1], axis[0]])
    side = end + _SIDE_STEPS[:, :1] * axis + (_SIDE_STEPS[:, 1:] * (0.5 * plug_w + 3.0)) * nrm
    local_table = median(_remap_colour_opencv(image, side), axis=0)
    return _plug_face_numpy(image, end, axis, colour[first:last][ok[first:last]],
                            local_table, cable_width_px, step)


def _captured(monkeypatch, name: str, seed: int, n_scenes: int) -> list[tuple]:
    """The arguments (copies) of every call of ``grasp.<name>`` while the pipeline runs
    on ``n_scenes`` simulated scenes."""
    calls = []
    kernel = getattr(grasp, name)

    def record(*args):
        calls.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        return kernel(*args)

    monkeypatch.setattr(grasp, name, record)
    rng = np.random.default_rng(seed)
    for _ in range(n_scenes):
        estimate_grasps(simulate_cable_scene(rng).image)
    monkeypatch.undo()
    return calls


@needs_float_remap
def test_plug_end_equals_its_numpy_code_on_bench_scenes(monkeypatch) -> None:
    calls = _captured(monkeypatch, "_plug_end", 11, 25)
    assert len(calls) >= 15
    moved = 0
    for args in calls:
        got = _plug_end(*args)
        want = _plug_end_numpy(*args)
        np.testing.assert_array_equal(got, want)
        moved += not np.array_equal(got, args[1])
    assert moved >= 1  # a face found past the mask's end, not only ends left as they were


def test_stretch_cues_equal_the_calls_they_replace(monkeypatch) -> None:
    calls = _captured(monkeypatch, "_stretch_cues", 12, 12)
    assert len(calls) >= 20
    # and a stretch off the mask but for two samples: no cues
    mask, image, pts, s, tan, half, wide_above, cable_color, step = calls[0]
    few = np.zeros_like(mask)
    few[np.rint(pts[:2, 1]).astype(int), np.rint(pts[:2, 0]).astype(int)] = 1
    calls.append((few, image, pts, s, tan, half, wide_above, cable_color, step))
    leads = set()
    for mask, image, pts, s, tan, half, wide_above, cable_color, step in calls:
        got = _stretch_cues(mask, image, pts, s, tan, half, wide_above, cable_color, step)
        off, width = cross_sections(mask, pts, tan, half)
        ok = np.isfinite(off)
        centres, colour = _centres_colours(pts, tan, off, width, image, mask.shape[1],
                                           mask.shape[0])
        for a, b in zip(got[:5], (off, width, ok, centres, colour), strict=True):
            assert np.array_equal(a, b, equal_nan=True)
        if len(pts) < 4 or np.count_nonzero(ok) < 3:
            assert got[5] == -1
            leads.add(-1)
            continue
        lead = int(ok.argmax())
        assert got[5] == lead
        leads.add(min(lead, 1))
        want = _connector_cues(colour[lead:], width[lead:], s[lead:], ok[lead:], wide_above,
                               cable_color, step)
        for a, b in zip(got[6:], want, strict=True):
            assert np.array_equal(a, b)
    assert -1 in leads and 0 in leads


def test_one_mask_grid_serves_the_start_search_and_the_traces() -> None:
    from sensorimotor.cable.segment import segment_cable
    from sensorimotor.cable.trace import _mask_grid, _padded, find_start, trace_cable

    rng = np.random.default_rng(13)
    for _ in range(6):
        seg = segment_cable(simulate_cable_scene(rng).image)
        grid = _mask_grid(seg.mask, seg.width_px, None, seg.bbox)
        start = find_start(seg.mask, seg.contour, seg.width_px, box=seg.bbox)
        assert start is not None
        with_grid = find_start(seg.mask, seg.contour, seg.width_px, box=seg.bbox, grid=grid)
        assert all(np.array_equal(a, b) for a, b in zip(start, with_grid, strict=True))
        plain = trace_cable(seg.mask, *start, seg.width_px, box=seg.bbox)
        shared = trace_cable(seg.mask, *start, seg.width_px, box=seg.bbox, grid=grid)
        assert np.array_equal(plain.centerline, shared.centerline)
        assert np.array_equal(plain.widths, shared.widths)
    # a grid of another mask, or with too narrow a border, is not read
    other = seg.mask.copy()
    assert _padded(other, 4, seg.bbox, grid) is not grid
    assert _padded(seg.mask, grid.pad + 1, seg.bbox, grid) is not grid
    assert _padded(seg.mask, grid.pad, seg.bbox, grid) is grid


def test_median_colour_reads_a_strided_view_as_its_copy() -> None:
    from sensorimotor.cable.pipeline import _median_colour

    rng = np.random.default_rng(14)
    image = rng.integers(0, 256, (480, 640, 3)).astype(np.uint8)
    for step in (1, 3, 8):
        view = image[::step, ::step]
        assert np.array_equal(_median_colour(view), _median_colour(np.ascontiguousarray(view)))
        assert np.array_equal(_median_colour(view), np.median(view.reshape(-1, 3), axis=0))
