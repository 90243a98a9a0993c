"""``sensorimotor demo``: every finished skill on built-in simulated scenes, one report.

A skill takes part by holding a ``demo`` module with a function
``section(out_dir: Path, rng: numpy.random.Generator) -> sensorimotor.viz.Section`` that
runs the skill on simulated scenes, writes its pictures into ``out_dir`` (file names
prefixed with the skill's name) and returns the section with the figures it measured.
"""

from __future__ import annotations

import importlib
import importlib.util
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["DEMO_SKILLS", "DemoReport", "available_sections", "run_demo"]

# Report order; a skill without a ``demo`` module is not finished and is left out.
DEMO_SKILLS = ("camera", "cable", "graspnet", "tracking", "planning")


@dataclass(frozen=True)
class DemoReport:
    index: Path  # the report's index.html
    sections: list[str]  # the skills that ran, in report order


def available_sections() -> list[str]:
    """The skills that have a demo section, in report order."""
    found = []
    for skill in DEMO_SKILLS:
        if importlib.util.find_spec(f"sensorimotor.{skill}") is None:
            continue
        if importlib.util.find_spec(f"sensorimotor.{skill}.demo") is not None:
            found.append(skill)
    return found


def run_demo(out_dir: Path, skills: Sequence[str] | None = None, seed: int = 0) -> DemoReport:
    """Run the demo sections of ``skills`` (default: all finished ones) into ``out_dir``."""
    import numpy as np
    from tqdm import tqdm

    from sensorimotor.viz.report import write_report

    available = available_sections()
    chosen = list(available) if not skills else list(skills)
    unknown = [s for s in chosen if s not in available]
    if unknown:
        raise ValueError(f"skills: no demo section for {', '.join(unknown)} "
                         f"(available: {', '.join(available)})")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sections = []
    progress = tqdm(chosen, desc="demo", unit="section", disable=None)
    for i, skill in enumerate(progress):
        progress.set_postfix_str(skill)
        module = importlib.import_module(f"sensorimotor.{skill}.demo")
        rng = np.random.default_rng([seed, i])
        start = time.perf_counter()
        section = module.section(out_dir, rng)
        sections.append(replace(section, seconds=time.perf_counter() - start))
    index = write_report(sections, out_dir)
    return DemoReport(index=index, sections=chosen)
