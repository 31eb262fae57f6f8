"""Shared fixtures: one rendered bench (marker on a board, robot camera) per session, and the
real photos in ``tests/data/real`` (see its README; a missing file fails the test)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "tests" / "data" / "real"


@pytest.fixture(scope="session")
def bench():
    from diagrams.detector_bench import build

    return build()


@pytest.fixture(scope="session")
def real_data() -> Path:
    """The folder of real images made by others (``tests/data/real``)."""
    assert REAL.is_dir(), f"real test images missing: {REAL}"
    return REAL
