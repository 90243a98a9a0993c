"""The planning benchmark's quick version runs end to end and reports every figure."""

import json

from sensorimotor.cli import main


def test_quick_benchmark(tmp_path, capsys):
    assert main(["bench", "planning", "--quick", "--out", str(tmp_path)]) == 0
    table = capsys.readouterr().out
    assert "| all | noisy |" in table and "step median ms" in table
    results = json.loads((tmp_path / "planning.json").read_text())
    overall = results["summary"]["all/ideal"]
    assert overall["runs"] == 6
    assert overall["collisions"] == 0 and overall["no_verdict"] == 0
    assert overall["agree"] == overall["certified"]
    assert set(results["speed"]) == {"ideal", "noisy", "dead5"}
