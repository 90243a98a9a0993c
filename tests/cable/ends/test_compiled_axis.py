"""The compiled glue of the end's axis and the tangent gives what its NumPy code gave: the
end's axis (:func:`_end_axis`, to rounding: OpenBLAS's matrix-vector products fuse multiply and add)
on the ends of bench scenes, its parabola NumPy's ``polyfit``, and the tangent's line and
direct ellipse fit (:func:`_line_and_ellipse`) those of the functions it calls."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sensorimotor.cable.grasp as grasp
from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.ellipse import (
    _direct_fit,
    _ellipse_stats,
    _line_and_ellipse,
    fit_line,
    principal_direction,
)
from sensorimotor.cable.grasp import (
    _bilinear_colour,
    _closed_sections,
    _Cues,
    _end_axis,
    _fit_parabola,
    _share,
    _Stretch,
)
from sensorimotor.cable.trace import _interp_at, cross_sections, median
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene


def _centroid(points: np.ndarray) -> np.ndarray:
    return points.sum(axis=0) / len(points)


def _parabola_numpy(t: np.ndarray, n: np.ndarray) -> tuple[float, float, float]:
    q2, q1, q0 = np.polyfit(t, n, 2)
    return float(q2), float(q1), float(q0)


def _end_axis_numpy(st: _Stretch, cues: _Cues, first: int, last: int, mask: np.ndarray,
              image: np.ndarray, half: int, cable_width_px: float, opts: grasp.GraspOptions,
              step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_end_axis` as it was in NumPy (grasp.py at 78241c8)."""
    pts, s, tan, ok, centres, colour = st.pts, st.s, st.tan, st.ok, st.centres, st.colour
    wide = cues.wide
    found = last > first
    # the end's axis: the direction of the plain cable just behind the connector (a
    # plug is often nearly square, its own samples fix its axis poorly), through the
    # connector's re-centred samples; for a bare end, the last two widths of cable
    if found:
        sel = np.arange(first, last)
        behind = np.flatnonzero((s >= s[min(last, len(s) - 1)] + 1.0)
                                & (s <= s[min(last, len(s) - 1)] + 3.0 * cable_width_px)
                                & ok & ~cues.flag)
    else:
        # away from the end face, where slanted sections are cut short
        sel = np.flatnonzero((s >= s[0] + 0.75 * cable_width_px)
                             & (s <= s[0] + max(3.0 * cable_width_px, 6.0)))
        behind = sel
        if wide[sel].any():
            # a short stub past a crossing (the trace came through it to a bare tip, or
            # to a plug the mask missed): the crossing's runs are wide, their centres lie
            # off the end's axis, and its axis and bend read from them point along the
            # other strand; the trace's own points stand in for them there (through a
            # crossing the windows go straight on)
            centres = centres.copy()
            centres[wide] = pts[wide]
    sel = sel[ok[sel]]
    if behind.size >= 3:
        on_behind = centres[behind]
        cb = _centroid(on_behind)
        axis = principal_direction(on_behind - cb)
        c = cb
        if sel.size:  # the connector's samples fix the axis's position across
            nrm = np.array([-axis[1], axis[0]])
            c = cb + median((centres[sel] - cb) @ nrm) * nrm
    elif sel.size >= 3:
        c = _centroid(centres[sel])
        axis = principal_direction(centres[sel] - c)
    else:
        c = centres[int(np.argmax(ok))]
        axis = tan[0].copy()
    # outwards: from the cable a few widths in to the tip (the tangent at the tip itself
    # follows the trace's last, shortest step, which may point anywhere); past a
    # connector, from the cable behind it to the connector's samples (the trace may hook
    # round inside a wide plug, out to a corner of its face or a spur of its mask there,
    # and its tip then lies aside of the axis or even behind the connector's centre)
    if found and behind.size >= 3 and sel.size:
        outward = _centroid(centres[sel]) - cb
    else:
        on_cable = np.flatnonzero(ok)  # (two rows by index: no boolean copy of them all)
        back = centres[on_cable[min(len(on_cable) - 1, max(2, int(3.0 * cable_width_px)))]]
        outward = centres[on_cable[0]] - back
    if not (outward[0] or outward[1]):
        outward = -tan[0]
    if np.dot(axis, outward) < 0:
        axis = -axis
    if found and sel.size >= 3:
        # the axis across: chords square to the axis through the plug's middle (the
        # trace may run slanted through a plug wider than its windows, and slanted
        # chords near the end face lean towards a corner)
        t_sel = (centres[sel] - c) @ axis
        ts = np.arange(float(t_sel.min()) + 2.0, float(t_sel.max()) - 2.0 + 1e-9, 1.0)
        if ts.size >= 3:
            chords = c + ts[:, None] * axis
            along = np.empty((ts.size, 2))  # (np.tile's wrapper costs several times more)
            along[:] = axis
            off_ax, wid_ax = cross_sections(mask, chords, along, half)
            plug_wide = np.isfinite(off_ax) & (
                wid_ax > opts.connector_width_factor * cable_width_px)
            if np.count_nonzero(plug_wide) < 3 and _share(wide[first:last]) <= 0.5:
                # a plug seen by its colour whose lighter ridge matches the table: the
                # mask splits it along its length into two strips (a fork), the trace
                # follows one, and the chords read one strip; across the slit closed
                # (both strips are of the plug's colour: a strand of cable beside a plug
                # whose mask is a thin line, closed onto it, is not)
                off_c, wid_c = _closed_sections(mask, chords, along, half, cable_width_px)
                wide_c = np.isfinite(off_c) & (
                    wid_c > opts.connector_width_factor * cable_width_px)
                if np.count_nonzero(wide_c) >= 3:
                    nrm = np.array([-axis[1], axis[0]])
                    on_plug = chords[wide_c]
                    mid = on_plug[len(on_plug) // 2]
                    o, q = float(median(off_c[wide_c])), 0.25 * float(median(wid_c[wide_c]))
                    strips = _bilinear_colour(image, np.array([mid + (o - q) * nrm,
                                                               mid + (o + q) * nrm]))
                    plug_colour = median(colour[first:last], axis=0)
                    if float(np.max(np.abs(strips - plug_colour))) <= step:
                        off_ax, plug_wide = off_c, wide_c
            if np.count_nonzero(plug_wide) >= 3:
                c = c + float(median(off_ax[plug_wide])) * np.array([-axis[1], axis[0]])
    base = c + np.dot(centres[sel[-1] if sel.size else 0] - c, axis) * axis
    if not found and sel.size >= 5:
        # a bare end may bend right up to its tip: a parabola across the axis through
        # the re-centred samples, followed from the one nearest the tip along its tangent
        nrm = np.array([-axis[1], axis[0]])
        t = (centres[sel] - c) @ axis
        n = (centres[sel] - c) @ nrm
        t0 = float(t.max())
        if t0 - float(t.min()) > cable_width_px:  # (np.ptp, without its wrapper)
            q2, q1, q0 = _parabola_numpy(t, n)
            base = c + t0 * axis + (q2 * t0 * t0 + q1 * t0 + q0) * nrm
            d = axis + (2.0 * q2 * t0 + q1) * nrm
            axis = d / math.hypot(d[0], d[1])
    return c, axis, base, centres


@pytest.mark.parametrize("seed", range(5))
def test_parabola_is_polyfits(seed):
    rng = np.random.default_rng(seed)
    for _ in range(50):
        k = int(rng.integers(5, 40))
        t = np.sort(rng.uniform(-30.0, 30.0, k))
        n = rng.uniform(-0.05, 0.05) * t * t + rng.uniform(-1, 1) * t + rng.normal(0, 0.5, k)
        assert np.allclose(_fit_parabola(t, n), _parabola_numpy(t, n), rtol=1e-7, atol=1e-9)


def test_parabola_through_two_distinct_abscissae_is_the_least_squares_line():
    t = np.array([1.0, 1.0, 1.0, 3.0, 3.0])
    n = np.array([0.0, 0.2, -0.2, 2.0, 2.0])  # means 0 at t = 1 and 2 at t = 3
    q2, q1, q0 = _fit_parabola(t, n)
    assert q2 == 0.0 and math.isclose(q1, 1.0) and math.isclose(q0, -1.0, abs_tol=1e-12)
    assert _fit_parabola(np.full(5, 2.0), np.arange(5.0)) == (0.0, 0.0, 2.0)  # one t


def _captured_axes(n_scenes: int) -> list[tuple]:
    """The arguments of every :func:`_end_axis` call on some bench scenes."""
    calls = []
    real = grasp._end_axis

    def spy(*args):
        calls.append(args)
        return real(*args)

    rng = np.random.default_rng([3, 17])
    lights = ("normal", "low", "high", "gradient", "shadow")
    grasp._end_axis = spy
    try:
        for i in range(n_scenes):
            scene = simulate_cable_scene(rng, CableSceneOptions(lighting=lights[i % 5]))
            estimate_grasps(scene.image)
    finally:
        grasp._end_axis = real
    return calls


def test_the_compiled_axis_is_the_numpy_one_on_bench_ends():
    calls = _captured_axes(40)
    found = sum(args[3] > args[2] for args in calls)
    assert len(calls) >= 80 and 20 <= found < len(calls)  # both plugs and bare ends
    for args in calls:
        want = _end_axis_numpy(*args)
        got = _end_axis(*args)
        for a, b in zip(got, want, strict=True):
            assert a.shape == b.shape
            assert np.allclose(a, b, rtol=0.0, atol=1e-6)


def test_a_bare_end_bending_up_to_its_tip_follows_the_parabola():
    # samples along n = 0.01 t^2 bending off the +u axis, tip at t = 0, cable towards +t
    t = np.arange(0.0, 30.0)
    pts = np.stack([60.0 - t, 50.0 + 0.01 * (t - 30.0) ** 2], axis=1)
    tan = np.tile([-1.0, 0.0], (len(t), 1))
    ok = np.ones(len(t), dtype=bool)
    zeros = np.zeros(len(t), dtype=bool)
    st = _Stretch(pts, t, tan, np.zeros(len(t)), np.full(len(t), 6.0), ok, pts.copy(),
                  np.zeros((len(t), 3)))
    cues = _Cues(zeros, np.zeros((len(t), 3)), np.zeros(len(t)), zeros, zeros)
    mask = np.zeros((100, 100), dtype=bool)
    image = np.zeros((100, 100, 3), np.uint8)
    _, axis, base, _ = _end_axis(st, cues, 0, 0, mask, image, 17, 6.0, grasp.GraspOptions(),
                                 10.0)
    # from the sample nearest the tip of those from 0.75 widths in (t = 5), on the
    # curve, along its tangent there pointing out of the cable (dv/dt = -0.5 there)
    assert np.allclose(base, [55.0, 50.0 + 0.01 * 25.0 ** 2], atol=0.02)
    assert np.allclose(axis, np.array([1.0, 0.5]) / math.hypot(1.0, 0.5), atol=0.005)
    want = _end_axis_numpy(st, cues, 0, 0, mask, image, 17, 6.0, grasp.GraspOptions(), 10.0)
    assert np.allclose(base, want[2]) and np.allclose(axis, want[1])


@pytest.mark.parametrize("seed", range(3))
def test_line_and_ellipse_is_the_fits_it_calls(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(5, 40))
        t = np.sort(rng.uniform(0.0, rng.uniform(0.2, 3.0), n))
        a, b = rng.uniform(20, 200), rng.uniform(5, 20)
        p = np.stack([a * np.cos(t), b * np.sin(t)], axis=1) + rng.normal(0, 0.3, (n, 2))
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        i = int(rng.integers(0, n))
        q = p[i] + rng.normal(0, 1.0, 2)
        got = _line_and_ellipse(p, s, float(s[i]), float(q[0]), float(q[1]), True)
        c, d, res = fit_line(p)
        k = min(max(int(np.searchsorted(s, s[i])), 1), n - 1)
        forward = p[min(k + 1, n - 1)] - p[max(k - 2, 0)]
        if np.dot(d, forward) < 0:
            d = -d
        point = c + np.dot(q - c, d) * d
        assert np.allclose(got[:4], [*point, *d], atol=1e-9)
        assert math.isclose(got[4], float(np.sqrt(np.mean(res ** 2))), rel_tol=1e-9,
                            abs_tol=1e-12)
        assert np.allclose(got[5:7], forward)
        found, cu, cv, ea, eb, angle = _direct_fit(p)
        assert got[7] == found
        if found:
            want = (cu, cv, ea, eb, angle, *_ellipse_stats(p, cu, cv, ea, eb, angle,
                                                          float(q[0]), float(q[1])))
            assert np.allclose(got[8:], want, rtol=1e-12, atol=1e-12)
        else:
            assert np.isnan(got[8:]).all()
        assert np.isnan(_line_and_ellipse(p, s, float(s[i]), float(q[0]), float(q[1]),
                                          False)[8:]).all()


def test_interp_at_off_zero_is_numpys_interp():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        n = int(rng.integers(2, 30))
        xp = np.sort(rng.uniform(0, 50, n))
        fp = rng.normal(size=(n, 2)) * 100
        for x in (float(rng.uniform(-5, 55)), float(xp[rng.integers(0, n)])):
            want = [np.interp(x, xp, fp[:, 0]), np.interp(x, xp, fp[:, 1])]
            assert np.array_equal(_interp_at(fp, xp, x), want)
