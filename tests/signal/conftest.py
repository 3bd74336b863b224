"""Fixtures shared by the signal tests."""

import pytest

from eorinfer.signal import hmf, recombination


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder (and no shipped tables); the cache switched on; the in-memory
    caches cleared."""
    monkeypatch.setenv("EORINFER_CACHE", str(tmp_path))
    monkeypatch.setattr("eorinfer.utils.cache.SHIPPED_TABLES", tmp_path / "no-shipped-tables")
    monkeypatch.delenv("EORINFER_NO_CACHE", raising=False)
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()
    yield tmp_path / "signal"
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()
