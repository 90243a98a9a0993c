"""A trace that ends in a crossing it did not get through leaves a long thin strand of the
mask out; the pipeline then prefers a trace that leaves none over a longer one, and joins
two traces stuck in one knot from its two sides."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import CableOptions, estimate_grasps
from sensorimotor.cable.pipeline import STRAND_WIDTHS, _stitched, _untraced_strand
from sensorimotor.cable.trace import Trace
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene


def _mask_of(lines: list[np.ndarray], width: int, shape=(200, 300)) -> np.ndarray:
    canvas = np.zeros(shape, np.uint8)
    cv2.polylines(canvas, [np.rint(p).astype(np.int32) for p in lines], False, 1,
                  thickness=width)
    return canvas.astype(bool)


def _bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    return cv2.boundingRect(mask.view(np.uint8))


def test_a_strand_left_out_is_measured_in_cable_widths():
    main = np.array([[20.0, 100.0], [280.0, 100.0]])
    branch = np.array([[150.0, 100.0], [150.0, 190.0]])  # 90 px = 10 widths off the trace
    mask = _mask_of([main, branch], 9)
    got = _untraced_strand(mask, main, 9.0, _bbox(mask))
    assert got == pytest.approx((90 - 9) / 9.0, abs=1.0)  # beyond the trace's band
    assert got >= STRAND_WIDTHS
    # traced along both: nothing left out
    both = np.vstack([main[:1], [[150.0, 100.0]], branch[1:], branch[:1], main[1:]])
    assert _untraced_strand(mask, both, 9.0, _bbox(mask)) == 0.0


def test_a_plug_wider_than_the_cable_is_no_strand():
    line = np.array([[20.0, 100.0], [250.0, 100.0]])
    mask = _mask_of([line], 9)
    mask[88:113, 250:290] = True  # a plug 25 px wide, 40 long at the end
    assert _untraced_strand(mask, np.vstack([line, [[289.0, 100.0]]]), 9.0,
                            _bbox(mask)) < STRAND_WIDTHS


def _scene(seed: int, condition: int, index: int):
    rng = np.random.default_rng([seed, condition])
    for _ in range(index):
        simulate_cable_scene(rng, CableSceneOptions())
    return simulate_cable_scene(rng, CableSceneOptions())


@pytest.mark.parametrize(("seed", "index"), [(5, 69), (3, 86)])
def test_the_trace_that_leaves_no_strand_wins_over_a_longer_one(seed: int, index: int):
    # bench scenes (normal light) whose longest trace ended in a loop's crossing, 150 px
    # from the plug, and left the strand to it out; both ends must now be found
    scene = _scene(seed, 0, index)
    result = estimate_grasps(scene.image, CableOptions())
    assert result
    found = np.array([e.end_uv for e in result.ends])
    err = np.hypot(*(found[:, None, :] - scene.ends_uv[None, :, :]).transpose(2, 0, 1))
    assert min(err[0, 0] + err[1, 1], err[0, 1] + err[1, 0]) <= 10.0
    assert _untraced_strand(result.mask, result.centerline, result.segmentation.width_px,
                            result.segmentation.bbox) < STRAND_WIDTHS


def _trace(points) -> Trace:
    line = np.asarray(points, dtype=np.float64)
    n = len(line)
    return Trace(centerline=line, widths=np.full(n, 9.0), wide=np.zeros(n, bool),
                 window_centers=line[:-1], window_directions=np.tile([1.0, 0.0], (n - 1, 1)),
                 window_size=(9.0, 29.0), start_uv=line[0], truncated=np.array([False, n > 3]))


def test_two_traces_stuck_in_one_knot_are_joined_there():
    mask = _mask_of([np.array([[20.0, 100.0], [280.0, 100.0]])], 9)
    left = _trace([[140.0, 100.0], [80.0, 100.0], [20.0, 100.0]])  # from the knot out
    right = _trace([[165.0, 100.0], [220.0, 100.0], [250.0, 100.0], [280.0, 100.0]])
    joined = _stitched([left, right], mask, 9.0, _bbox(mask))
    assert joined is not None
    ends = {tuple(joined.centerline[0]), tuple(joined.centerline[-1])}
    assert ends == {(20.0, 100.0), (280.0, 100.0)}
    # each end keeps its own flags: the right trace's far end was cut by the border
    flags = dict(zip([tuple(joined.centerline[0]), tuple(joined.centerline[-1])],
                     joined.truncated, strict=True))
    assert flags[(280.0, 100.0)] and not flags[(20.0, 100.0)]
    assert len(joined.widths) == len(joined.centerline) == 7


def test_traces_that_overlap_or_leave_a_strand_are_not_joined():
    mask = _mask_of([np.array([[20.0, 100.0], [280.0, 100.0]])], 9)
    a = _trace([[20.0, 100.0], [150.0, 100.0]])
    same = _trace([[30.0, 100.0], [90.0, 100.0], [160.0, 100.0]])  # the same stretch
    assert _stitched([a, same], mask, 9.0, _bbox(mask)) is None
    short = _trace([[160.0, 100.0], [200.0, 100.0]])  # 80 px left out beyond it
    assert _stitched([a, short], mask, 9.0, _bbox(mask)) is None


def test_a_knot_both_traces_got_stuck_in_is_crossed():
    # bench scene (normal light, seed 8): a loop one cable width across, 200 px from
    # the plug; each trace ended in it, each leaving the other side out
    scene = _scene(8, 0, 40)
    result = estimate_grasps(scene.image, CableOptions())
    assert result
    found = np.array([e.end_uv for e in result.ends])
    err = np.hypot(*(found[:, None, :] - scene.ends_uv[None, :, :]).transpose(2, 0, 1))
    assert min(err[0, 0] + err[1, 1], err[0, 1] + err[1, 0]) <= 10.0
