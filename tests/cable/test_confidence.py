"""An end's confidence is a logistic model of cues of a wrong end: few clean samples
around the grasp point, the end lying against another strand of the cable, mask left
uncovered beyond the end or anywhere along the trace."""

from __future__ import annotations

import json
from dataclasses import replace

import cv2
import numpy as np
import pytest

from sensorimotor.cable import CableOptions, EndCues, end_confidence, estimate_grasps
from sensorimotor.cable.pipeline import _topology_cues
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene

CLEAN = EndCues(clean_share=1.0, residual_px=0.3, against_strand_widths=5.0, truncated=False,
                missed_widths=0.0, untraced_strand_widths=0.0)


def test_each_cue_of_a_wrong_end_lowers_the_confidence():
    best = end_confidence(CLEAN)
    assert best > 0.95
    for worse in (replace(CLEAN, clean_share=0.5), replace(CLEAN, against_strand_widths=0.5),
                  replace(CLEAN, missed_widths=3.0), replace(CLEAN, untraced_strand_widths=8.0),
                  replace(CLEAN, residual_px=2.0)):
        assert end_confidence(worse) < best
    # an end lying on another strand, with few clean samples: more likely wrong than right
    assert end_confidence(replace(CLEAN, clean_share=0.8, against_strand_widths=0.3)) < 0.5
    # no clean sample at all, or a cue out of range, still gives a probability
    assert 0.0 <= end_confidence(replace(CLEAN, clean_share=0.0, residual_px=1e9)) < 0.01
    assert end_confidence(replace(CLEAN, against_strand_widths=np.inf)) == \
        pytest.approx(end_confidence(replace(CLEAN, against_strand_widths=2.5)))


def _mask_of(line: np.ndarray, width: int, shape=(200, 300)) -> np.ndarray:
    canvas = np.zeros(shape, np.uint8)
    cv2.polylines(canvas, [np.rint(line).astype(np.int32)], False, 1, thickness=width)
    return canvas.astype(bool)


def test_an_end_against_its_own_strand_is_measured_in_widths():
    # a "6": the cable runs down, loops, and its end comes back to touch the straight run
    t = np.linspace(0.0, 1.5 * np.pi, 200)
    down = np.column_stack([np.full(80, 100.0), np.linspace(20.0, 140.0, 80)])
    loop = np.column_stack([140.0 - 40.0 * np.cos(t), 140.0 + 40.0 * np.sin(t)])
    line = np.vstack([down, loop, [[108.0, 100.0]]])
    mask = _mask_of(line, 9)
    against, missed, strand = _topology_cues(mask, line, [line[0], line[-1]], 9.0,
                                             cv2.boundingRect(mask.view(np.uint8)))
    assert against[0] > 4.0  # the top end is far from the rest of the cable
    assert against[1] == pytest.approx(8.0 / 9.0, abs=0.1)  # 8 px from the straight run
    assert missed == [0.0, 0.0] and strand == 0.0


@pytest.mark.parametrize(("index", "end"), [(27, 1), (29, 0)])
def test_the_wrong_ends_of_bench_scenes_get_a_low_confidence(index, end):
    # normal light, seed 0 (condition 0): the images with a failed end; each wrong end
    # lies against another strand or leaves mask uncovered beyond it (image 5's end A,
    # once among them, is now right: tests/cable/ends/test_tip_on_own_trace.py)
    rng = np.random.default_rng([0, 0])
    for _ in range(index):
        simulate_cable_scene(rng, CableSceneOptions(lighting="normal"))
    scene = simulate_cable_scene(rng, CableSceneOptions(lighting="normal"))
    result = estimate_grasps(scene.image, CableOptions())
    assert result
    err = [float(np.min(np.hypot(*(scene.ends_uv - e.end_uv).T))) for e in result.ends]
    assert err[end] > 5.0  # still wrong (if this fails, the trace improved: pick others)
    assert result.ends[end].confidence < 0.2
    json.dumps(result.to_dict())  # the cues are in the JSON
    assert set(result.to_dict()["ends"][end]["cues"]) == {
        "clean_share", "residual_px", "against_strand_widths", "truncated", "missed_widths",
        "untraced_strand_widths"}


def test_the_right_ends_of_bench_scenes_are_confident():
    rng = np.random.default_rng([0, 0])
    confident = []
    for _ in range(5):  # images 0-4 of the same draw: both ends right
        scene = simulate_cable_scene(rng, CableSceneOptions(lighting="normal"))
        result = estimate_grasps(scene.image, CableOptions())
        for e in result.ends:
            assert float(np.min(np.hypot(*(scene.ends_uv - e.end_uv).T))) <= 5.0
            confident.append(e.confidence)
    assert min(confident) > 0.9


def test_the_quick_bench_reports_how_well_the_confidence_flags_wrong_ends(tmp_path):
    from sensorimotor.cli import main

    assert main(["bench", "cable", "--quick", "--out", str(tmp_path)]) == 0
    got = json.loads((tmp_path / "cable.json").read_text())
    for r in got["simulated"].values():
        flagged, wrong = r["wrong_ends_flagged"]
        assert 0 <= flagged <= wrong
        assert 0.0 <= r["confident_share"] <= 1.0
        assert r["confidence_auroc"] is None or 0.0 <= r["confidence_auroc"] <= 1.0
    assert set(got["bare_tables"]) == set(got["simulated"])
    assert all(0.0 <= r["no_cable"] <= 1.0 for r in got["bare_tables"].values())
    speed = got["speed"]
    assert 0.0 < speed["best_of_repeats_median_ms"] <= speed["p90_ms"]
    assert "Confidence" in (tmp_path / "cable.md").read_text()
