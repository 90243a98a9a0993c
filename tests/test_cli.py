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
