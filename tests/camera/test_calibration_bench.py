"""``sensorimotor bench calibration --quick``: the smoke version of the benchmark runs."""

from __future__ import annotations

import json

from sensorimotor.cli import main


def test_calibration_benchmark_quick(tmp_path, capsys):
    assert main(["bench", "calibration", "--quick", "--out", str(tmp_path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    data = json.loads((tmp_path / "calibration.json").read_text())
    assert data["meta"]["quick"] is True and printed["json"].endswith("calibration.json")
    assert "| figure | measured | target |" in data["table"]
    sim = data["sim"]
    assert sim["worst_focal_error_percent"] < 1.0 and sim["worst_baseline_error_percent"] < 1.0
    real = data["real"]
    if "skipped" not in real:  # ../shared present: 4 real pairs were calibrated
        assert real["n_detected"] == real["n_images"] == 8
        assert real["mono_rms_px"]["left"] < 0.3 and real["stereo_rms_px"] < 0.45
