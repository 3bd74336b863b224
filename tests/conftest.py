"""Shared fixtures: seeded generators, paths to the shared data, matplotlib clean-up."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("EORINFER_SHARED_DATA", REPO.parent / "shared" / "data"))
HASLAM64 = SHARED_DATA / "haslam408_nside64.fits"


def get_rng(offset: int = 0) -> np.random.Generator:
    """A seeded Generator; the seed can be overridden with EORINFER_TEST_SEED."""
    seed = int(os.environ.get("EORINFER_TEST_SEED", "20231213"))
    return np.random.default_rng(seed + offset)


@pytest.fixture
def rng() -> np.random.Generator:
    return get_rng()


@pytest.fixture
def haslam_path() -> Path:
    if not HASLAM64.is_file():
        pytest.skip(f"shared Haslam map not found at {HASLAM64}")
    return HASLAM64


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Point $EORINFER_CACHE at a temporary folder: tests never write the user's cache."""
    patch = pytest.MonkeyPatch()
    patch.setenv("EORINFER_CACHE", str(tmp_path_factory.mktemp("eorinfer-cache")))
    yield
    patch.undo()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


@pytest.fixture(autouse=True)
def _headless(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
