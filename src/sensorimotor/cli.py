"""The ``sensorimotor`` command line: one entry point, one subcommand per job.

Each skill package that has a command line holds a light ``cli`` module (it imports only
:mod:`argparse` at module level, and its heavy imports inside the handlers) with a
function ``register(commands)`` that adds its subcommands to :class:`Commands`. A handler
loads its inputs, calls one library function, writes its output and returns an exit code.

Any bad input (:class:`~sensorimotor.errors.InputError`, :class:`ValueError`, a missing
or unreadable file) ends with one line on stderr and exit code 2; ``--debug`` shows the
traceback instead.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import json
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["EXIT_BAD_INPUT", "Commands", "emit", "main", "notice_if_slow"]

EXIT_BAD_INPUT = 2

# Packages whose ``cli`` module, where it exists, adds subcommands (in this order).
_SKILL_PACKAGES = ("camera", "cable", "graspnet", "tracking", "planning", "sim")


@dataclass(frozen=True)
class Commands:
    """Where a skill's ``register`` adds its subcommands."""

    top: Any  # argparse subparsers of ``sensorimotor``
    sim: Any  # argparse subparsers of ``sensorimotor sim``

    def add(self, name: str, help: str, handler: Callable[[argparse.Namespace], int],
            *, json_flag: bool = True, sim: bool = False) -> argparse.ArgumentParser:
        """Add a subcommand (under ``sim`` when ``sim``) that runs ``handler(args)``."""
        group = self.sim if sim else self.top
        parser = group.add_parser(name, help=help, description=help)
        if json_flag:
            parser.add_argument("--json", action="store_true",
                                help="print machine-readable JSON on stdout")
        parser.set_defaults(func=handler)
        return parser


def emit(args: argparse.Namespace, result: Any, human: str) -> None:
    """Print ``result`` as JSON when ``--json`` was given, else the human text."""
    if getattr(args, "json", False):
        print(json.dumps(result, indent=None, default=_json_default))
    else:
        print(human)


@contextlib.contextmanager
def notice_if_slow(message: str, after_s: float = 5.0):
    """Print ``message`` on stderr if the ``with`` block is still running ``after_s``
    seconds after it began (a first run's one-off compile is otherwise minutes of silence;
    stderr keeps ``--json`` output clean). Nothing is printed for a block that ends
    sooner."""
    timer = threading.Timer(after_s, lambda: print(message, file=sys.stderr, flush=True))
    timer.daemon = True  # (never keeps the process alive)
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")


def _demo(args: argparse.Namespace) -> int:
    from sensorimotor.demo import run_demo

    report = run_demo(Path(args.out), skills=args.skill or None, seed=args.seed)
    emit(args, {"report": str(report.index), "sections": report.sections},
         f"wrote {report.index} ({len(report.sections)} sections: "
         f"{', '.join(report.sections)})")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from sensorimotor.bench import run_benchmark

    result = run_benchmark(args.name, out_dir=Path(args.out), quick=args.quick,
                           seed=args.seed)
    emit(args, {"json": str(result.json_path), "table": str(result.table_path),
                "results": result.results}, result.table)
    return 0


def _build_parser() -> argparse.ArgumentParser:
    from sensorimotor import __version__

    parser = argparse.ArgumentParser(
        prog="sensorimotor",
        description="Sensor-based robot arm skills: cable grasping, grasp detection, "
                    "stereo dart tracking and sensor-based arm planning.",
    )
    parser.add_argument("--version", action="version", version=f"sensorimotor {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback on errors")
    top = parser.add_subparsers(dest="command", metavar="COMMAND")
    top.required = True
    sim_parser = top.add_parser("sim", help="write simulated scenes with their ground truth",
                                description="Write simulated scenes with their ground truth.")
    sim = sim_parser.add_subparsers(dest="sim_command", metavar="SCENE")
    sim.required = True
    commands = Commands(top=top, sim=sim)

    demo = commands.add("demo", "run every finished skill on built-in simulated scenes and "
                        "write an HTML report", _demo)
    demo.add_argument("--out", default="demo", help="report folder (default: demo/)")
    demo.add_argument("--skill", action="append",
                      help="run only this section (repeatable)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")

    bench = commands.add("bench", "run a seeded benchmark and write results/NAME.json "
                         "plus a Markdown table", _bench)
    bench.add_argument("name", help="benchmark name (see `sensorimotor bench list`)")
    bench.add_argument("--out", default="results", help="results folder (default results/)")
    bench.add_argument("--quick", action="store_true",
                       help="a small version of the benchmark, for a smoke test")
    bench.add_argument("--seed", type=int, default=0, help="random seed (default 0)")

    for package in _SKILL_PACKAGES:
        name = f"sensorimotor.{package}.cli"
        if importlib.util.find_spec(f"sensorimotor.{package}") is None:
            continue
        if importlib.util.find_spec(name) is None:
            continue
        importlib.import_module(name).register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): argparse printed why
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("sensorimotor: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:  # InputError is a ValueError
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.filename and exc.strerror:
            message = f"{exc.filename}: {exc.strerror}"  # not "[Errno 2] ... 'path'"
        else:
            text = str(exc).strip()
            message = text.splitlines()[0] if text else type(exc).__name__
        print(f"sensorimotor: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
