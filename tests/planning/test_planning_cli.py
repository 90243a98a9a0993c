"""``sensorimotor plan`` and ``sensorimotor sim world`` through ``main([...])``."""

import json

import pytest

from sensorimotor.cli import main


@pytest.fixture
def world_file(tmp_path):
    path = tmp_path / "world.json"
    assert main(["sim", "world", "--seed", "3", "--stratum", "outer", "--out", str(path)]) == 0
    return path


def test_sim_world_then_plan_json(world_file, capsys):
    capsys.readouterr()
    data = json.loads(world_file.read_text())
    assert {"obstacles", "arm", "start", "goal"} <= set(data)
    assert main(["plan", str(world_file), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "reached" and out["collision"] is False
    assert out["topology"] == "torus" and out["min_clearance_m"] > 0


def test_plan_with_explicit_angles_limits_plot_and_gif(world_file, tmp_path, capsys):
    data = json.loads(world_file.read_text())
    s, g = data["start"], data["goal"]
    png, gif = tmp_path / "plan.png", tmp_path / "plan.gif"
    skin = tmp_path / "skin.yaml"
    skin.write_text("dead_fraction: 0.05\nnoise_std: 0.001\n")
    code = main(["plan", str(world_file), f"--start={s[0]},{s[1]}", f"--goal={g[0]},{g[1]}",
                 "--limits=-3.1,3.1,none", "--skin", str(skin),
                 "--plot", str(png), "--gif", str(gif)])
    assert code == 0
    text = capsys.readouterr().out
    assert "cylinder" in text and str(png) in text
    assert png.stat().st_size > 10_000 and gif.read_bytes()[:3] == b"GIF"
    # an existing picture is not overwritten without --force
    assert main(["plan", str(world_file), "--plot", str(png)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["plan", str(world_file), "--plot", str(png), "--force", "--ideal"]) == 0


def test_sim_world_refuses_to_overwrite(world_file, capsys):
    assert main(["sim", "world", "--seed", "4", "--out", str(world_file)]) == 2
    assert "exists" in capsys.readouterr().err


def test_unreachable_is_a_verdict_not_an_error(tmp_path, capsys):
    path = tmp_path / "trap.json"
    assert main(["sim", "world", "--seed", "1", "--stratum", "trapped", "--out", str(path)]) == 0
    capsys.readouterr()
    assert main(["plan", str(path), "--json", "--ideal"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "unreachable"


@pytest.mark.parametrize("args, message", [
    (["--start", "0,nan", "--goal", "1,1"], "--start"),
    (["--start", "0,0", "--goal", "1"], "--goal"),
    (["--start", "0,0", "--goal", "1,1", "--links", "0.4,0"], "link_lengths"),
    (["--start", "0,0", "--goal", "1,1", "--limits", "1,-1,none"], "limits"),
    (["--start", "0,0", "--goal", "1,1", "--limits", "1,x,none"], "limits"),
    (["--start", "0,0", "--goal", "1,1", "--limits=-3,3,-3"], "limits"),
])
def test_bad_arguments_are_one_line_errors(world_file, capsys, args, message):
    capsys.readouterr()
    assert main(["plan", str(world_file), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_bad_files_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"obstacles": [{"vertices": [[0.5, 0], [0.6, 0.1], [0.6, 0], [0.5, 0.1]]}]}')
    assert main(["plan", str(bad), "--start", "2,0", "--goal", "3,0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "self-intersecting" in err[0] and "bad.json" in err[0]
    assert main(["plan", str(tmp_path / "missing.json"), "--start", "0,0", "--goal", "1,1"]) == 2
    assert "missing.json" in capsys.readouterr().err
    box = tmp_path / "box.json"
    box.write_text('{"obstacles": [{"vertices": [[0.5, -0.1], [0.7, -0.1], [0.7, 0.1], '
                   '[0.5, 0.1]]}]}')
    assert main(["plan", str(box), "--start", "0,0", "--goal", "2,0"]) == 2
    assert "start" in capsys.readouterr().err
    skin = tmp_path / "dead.yaml"
    skin.write_text("dead_fraction: 1\n")
    assert main(["plan", str(box), "--start", "2,0", "--goal", "3,0", "--skin", str(skin)]) == 2
    assert "all sensors dead" in capsys.readouterr().err
