"""Shared fixtures: the real data in ``../shared/data`` (skipped with a reason if absent),
and the cable bench's simulated draws."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO / ".." / "shared" / "data").resolve()


def shared_path(*parts: str) -> Path:
    """A path under ``../shared/data``; skips the calling test when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not available: {path} is absent (it lives in ../shared/data "
                    "beside the repository)")
    return path


@pytest.fixture
def shared_data():
    """The ``shared_path`` function, as a fixture."""
    return shared_path


@pytest.fixture
def bench_cable_scene():
    """A function ``(seed, condition, index, lighting, distractors=None) -> CableScene``:
    image ``index`` of the cable bench's draw (``benchmarks/cable.py``) of ``seed`` and the
    condition of index ``condition``, drawn under ``lighting`` (normal, low, high,
    gradient, shadow) with ``distractors`` (the clutter condition's ``(3, 8)``) where
    given."""
    def draw(seed: int, condition: int, index: int, lighting: str,
             distractors: tuple[int, int] | None = None):
        rng = np.random.default_rng([seed, condition])
        options = CableSceneOptions(lighting=lighting) if distractors is None else \
            CableSceneOptions(lighting=lighting, distractors=distractors)
        for _ in range(index):
            simulate_cable_scene(rng, options)
        return simulate_cable_scene(rng, options)
    return draw


@pytest.fixture
def end_near():
    """A function ``(result, uv) -> CableEnd``: the end of a ``CableGrasps`` nearest the
    point ``uv`` (the true end it is scored against)."""
    def nearest(result, uv):
        return min(result.ends, key=lambda e: float(np.hypot(*(e.end_uv - uv))))
    return nearest
