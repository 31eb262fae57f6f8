"""Shared fixtures: one rendered bench (marker on a board, robot camera) per session."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT.parent / "shared" / "testdata" / "real"


@pytest.fixture(scope="session")
def bench():
    from diagrams.detector_bench import build

    return build()


@pytest.fixture(scope="session")
def real_data():
    if not REAL.is_dir():
        pytest.skip(f"real test images not found at {REAL} (shared/ beside the repo)")
    return REAL
