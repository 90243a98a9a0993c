"""A trace that took the wrong way at a crossing, back along cable it had traced, can end
in the middle of the cable: nothing lies uncovered past its ends, but the strand from
that crossing out to the true tip is left out, and it ends free."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.pipeline import _free_tips


def _mask_of(lines: list[np.ndarray], width: int, shape=(200, 300)) -> np.ndarray:
    canvas = np.zeros(shape, np.uint8)
    for line in lines:
        cv2.polylines(canvas, [np.rint(line).astype(np.int32)], False, 1, thickness=width)
    return canvas.astype(bool)


def _box(mask: np.ndarray) -> tuple[int, int, int, int]:
    return cv2.boundingRect(mask.view(np.uint8))


def test_a_strand_left_out_that_ends_free_gives_its_tip():
    # a "T": the trace covers the bar; the stem, 60 px up from its middle, is left out
    bar = np.column_stack([np.linspace(40.0, 260.0, 221), np.full(221, 150.0)])
    stem = np.array([[150.0, 150.0], [150.0, 90.0]])
    mask = _mask_of([bar, stem], 9)
    tips = _free_tips(mask, bar, 9.0, _box(mask))
    assert len(tips) == 1
    assert abs(tips[0][0] - 150.0) <= 5.0 and abs(tips[0][1] - 86.0) <= 5.0


def test_a_strand_left_out_between_two_traced_stretches_has_no_free_tip():
    # an "H" on its side: two traced bars joined by a strand the trace did not take
    top = np.column_stack([np.linspace(40.0, 260.0, 221), np.full(221, 60.0)])
    bottom = top + np.array([0.0, 90.0])
    rung = np.array([[150.0, 60.0], [150.0, 150.0]])
    mask = _mask_of([top, bottom, rung], 9)
    traced = np.vstack([top, bottom[::-1]])  # (the jump between them: no mask matters)
    assert _free_tips(mask, traced, 9.0, _box(mask)) == []


def test_a_short_stub_is_no_strand():
    bar = np.column_stack([np.linspace(40.0, 260.0, 221), np.full(221, 150.0)])
    stub = np.array([[150.0, 150.0], [150.0, 135.0]])  # under 2.5 widths past the band
    mask = _mask_of([bar, stub], 9)
    assert _free_tips(mask, bar, 9.0, _box(mask)) == []


def test_the_bench_scene_whose_trace_ended_mid_cable_is_mended(bench_cable_scene):
    # bench draw: high light (condition 2), seed 21, image 67: at its crossing the trace
    # went back along the first hump and ended there, 89 px from the plug's tip
    scene = bench_cable_scene(21, 2, 67, "high")
    result = estimate_grasps(scene.image)
    for truth in scene.ends_uv:
        assert min(np.hypot(*(e.end_uv - truth)) for e in result.ends) < 5.0
