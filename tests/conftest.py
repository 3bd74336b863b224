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


def lnl_rounding(basis: np.ndarray, coeffs: np.ndarray, t_model_k: np.ndarray,
                 data_k: np.ndarray, sigma_k: np.ndarray, c0: float = 0.0,
                 log_fg: bool = False) -> float:
    """How far two evaluations of a Gaussian ln L, equal in exact arithmetic, may differ.

    Two code paths that sum the same terms in a different order (numpy's np.dot against a C
    loop, FMA or not) give each channel's foreground sum s_f = sum_k a_k B_kf to within
    (n_coef + 1) eps sum_k |a_k B_kf| (the standard bound of a float64 dot product; +1 for
    the exp of ``logpoly``, T_fg = exp(s), where dT = T ds). ln L = c0 - 0.5 sum z_f^2 with
    z_f = (d_f - T_f) / sigma_f then moves by sum |z_f| |dT_f| / sigma_f to first order; the
    chi^2 sum and the constant add n_freq eps (|c0| + chi^2). A foreground of thousands of K
    against sigma ~ 10 mK makes this ~1e-11 relative of ln L: a fixed 1e-9 on
    |ln L| ~ 1e3-1e4 is below the rounding of the foreground itself.

    Parameters
    ----------
    basis : ndarray, shape (n_freq, n_coef)
        T_fg = basis @ a, or exp(basis @ a) where ``log_fg``.
    coeffs : ndarray, shape (n_coef,)
    t_model_k, data_k, sigma_k : ndarray, shape (n_freq,)
        Model, data and noise [K].
    c0 : float
        The constant of ln L.
    log_fg : bool

    Returns
    -------
    float
        An upper bound on |ln L_1 - ln L_2| from rounding alone.
    """
    eps = np.finfo(float).eps
    basis, coeffs = np.asarray(basis, float), np.asarray(coeffs, float)
    z = (np.asarray(data_k, float) - t_model_k) / sigma_k
    d_t = (basis.shape[1] + 1) * eps * np.abs(basis * coeffs).sum(axis=1)
    if log_fg:
        d_t *= np.exp(basis @ coeffs)
    return float(np.sum(np.abs(z) * d_t / sigma_k)
                 + z.size * eps * (abs(c0) + np.sum(z * z)))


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


@pytest.fixture(autouse=True)
def _no_interrupt_state_leaks():
    """A test must leave no open deferred block and no pending signal behind: such state
    would hold back (or replay) the next test's SIGTERM. Checked, never silently reset."""
    yield
    import sys

    mod = sys.modules.get("eorinfer.utils.interrupt")
    if mod is not None:
        assert not mod._deferring, f"a deferred block was left open: {mod._deferring}"
        assert mod._pending is None, f"a signal was left pending: {mod._pending}"
