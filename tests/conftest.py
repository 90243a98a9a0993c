"""Shared fixtures: the real data in ``../shared/data`` (skipped with a reason if absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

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
