"""``sensorimotor bench NAME``: run a seeded benchmark, write its JSON and Markdown table.

Benchmarks live in the repository's ``benchmarks/`` folder (not installed). A benchmark
``benchmarks/NAME.py`` defines ``run(*, quick: bool, seed: int, out_dir: Path) -> dict``
returning JSON-ready results with a ``"table"`` entry holding a Markdown table. The runner
writes ``out_dir/NAME.json`` and ``out_dir/NAME.md``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["BenchResult", "benchmarks_dir", "list_benchmarks", "median_seconds",
           "run_benchmark"]


@dataclass(frozen=True)
class BenchResult:
    json_path: Path
    table_path: Path
    results: dict[str, Any]
    table: str


def median_seconds(fn, reps: int) -> float:
    """Median wall time of ``fn()`` over ``reps`` calls after one warm-up call [s]."""
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(statistics.median(ts))


def benchmarks_dir() -> Path:
    """The benchmarks folder: ``$SENSORIMOTOR_BENCHMARKS`` or the repository's."""
    env = os.environ.get("SENSORIMOTOR_BENCHMARKS")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "benchmarks"


def list_benchmarks() -> list[str]:
    root = benchmarks_dir()
    if not root.is_dir():
        return []
    return sorted(p.stem for p in root.glob("*.py") if not p.name.startswith("_"))


def run_benchmark(name: str, out_dir: Path = Path("results"), *, quick: bool = False,
                  seed: int = 0) -> BenchResult:
    """Run ``benchmarks/NAME.py`` and write ``out_dir/NAME.json`` and ``NAME.md``."""
    from sensorimotor.cli import _json_default

    names = list_benchmarks()
    if name == "list":
        table = "\n".join(names) if names else "(no benchmarks found)"
        return BenchResult(Path(), Path(), {"benchmarks": names}, table)
    if name not in names:
        raise ValueError(f"no benchmark named {name!r} in {benchmarks_dir()} "
                         f"(available: {', '.join(names) or 'none'})")
    spec = importlib.util.spec_from_file_location(f"sensorimotor_bench_{name}",
                                                  benchmarks_dir() / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results = module.run(quick=quick, seed=seed, out_dir=out_dir)
    results = dict(results)
    results.setdefault("meta", {}).update({
        "benchmark": name, "quick": quick, "seed": seed,
        "seconds": round(time.perf_counter() - start, 2),
        "python": platform.python_version(), "machine": platform.machine(),
        "cpus": os.cpu_count(),
    })
    table = str(results.get("table", ""))
    json_path = out_dir / f"{name}.json"
    table_path = out_dir / f"{name}.md"
    json_path.write_text(json.dumps(results, indent=2, default=_json_default) + "\n")
    table_path.write_text(f"# Benchmark `{name}`\n\n{table}\n")
    return BenchResult(json_path, table_path, results, table)
