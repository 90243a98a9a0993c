"""The command line's shared behaviour: help, bad input, JSON."""

from sensorimotor.cli import main


def test_help_exits_zero(capsys):
    assert main(["--help"]) == 0
    assert "demo" in capsys.readouterr().out


def test_unknown_command_is_a_usage_error(capsys):
    assert main(["no-such-command"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_unknown_benchmark_is_one_line_exit_2(capsys):
    assert main(["bench", "no-such-benchmark"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no benchmark named" in err[0]


def test_unknown_demo_section_is_one_line_exit_2(capsys):
    assert main(["demo", "--skill", "nonsense", "--out", "unused"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no demo section" in err[0]


def test_demo_writes_a_report_with_the_section(tmp_path, capsys):
    # the cable section is the quickest; every section runs in `make demo`
    assert main(["demo", "--skill", "cable", "--out", str(tmp_path), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["sections"] == ["cable"]
    page = (tmp_path / "index.html").read_text()
    assert "<img src='cable_" in page and "<table>" in page


def test_bench_list_names_every_benchmark(capsys):
    assert main(["bench", "list"]) == 0
    names = capsys.readouterr().out.split()
    assert {"cable", "calibration", "grasp", "planning", "tracking"} <= set(names)


def test_a_missing_file_is_named_without_errno_noise(capsys, tmp_path):
    missing = tmp_path / "nowhere.json"
    assert main(["plan", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(missing) in err and "Errno" not in err and len(err.splitlines()) == 1


def test_notice_if_slow_speaks_only_for_a_slow_block(capsys):
    import time

    from sensorimotor.cli import notice_if_slow

    with notice_if_slow("still compiling", after_s=0.05):
        time.sleep(0.4)
    assert capsys.readouterr().err.strip() == "still compiling"
    with notice_if_slow("still compiling", after_s=0.2):
        pass
    time.sleep(0.4)  # (a timer left running would print by now)
    assert capsys.readouterr().err == ""
