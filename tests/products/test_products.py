"""The products package: low in the layers, typed noise contract, file round trips."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from eorinfer.errors import InputError
from eorinfer.pipeline.observed_data import read_spectrum_data
from eorinfer.products.observed import (
    ObservedSpectrum,
    read_observed_fields,
    write_observed_spectrum,
)

PRODUCTS = Path(__file__).resolve().parents[2] / "eorinfer" / "products"
ALLOWED = {"_typing", "_version", "errors", "utils", "config", "products"}


def test_products_import_no_physics_or_inference():
    bad = []
    for path in PRODUCTS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            for mod in mods:
                parts = mod.split(".")
                if parts[0] == "eorinfer" and len(parts) > 1 and parts[1] not in ALLOWED:
                    bad.append(f"{path.name} imports {mod}")
    assert not bad, bad


def _spectrum(**extra):
    f = np.linspace(50.0, 100.0, 11)
    t = 3000.0 * (f / 75.0) ** -2.5
    rel = np.full(f.size, 2.7e-6)
    return ObservedSpectrum(freq_mhz=f, t_k=t, sigma_k=t * rel, delta_rel=rel,
                            meta={"signal_mk": list(-100.0 * np.ones(f.size)), "source": "x"},
                            **extra)


def test_typed_noise_contract_round_trips(tmp_path):
    w = np.linspace(0.5, 1.0, 11)
    data = _spectrum(weights=w)
    path = write_observed_spectrum(data, tmp_path / "data.nc")
    back = read_spectrum_data(path)
    np.testing.assert_array_equal(back.delta_rel, data.delta_rel)
    np.testing.assert_array_equal(back.weights, w)
    np.testing.assert_array_equal(back.channel_weights, w)
    np.testing.assert_array_equal(back.meta["signal_mk"], data.meta["signal_mk"])
    assert "delta_rel" not in back.meta and "rel_noise" not in back.meta
    # the stored variable keeps its name, so older data.nc files read the same
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["rel_noise"].values, data.delta_rel)


def test_rel_noise_falls_back_to_sigma_over_t():
    data = _spectrum()
    plain = ObservedSpectrum(freq_mhz=data.freq_mhz, t_k=data.t_k, sigma_k=data.sigma_k)
    assert plain.delta_rel is None and plain.weights is None
    np.testing.assert_allclose(plain.rel_noise, data.delta_rel, rtol=1e-12)
    np.testing.assert_array_equal(plain.channel_weights, np.ones(11))


def test_bad_typed_fields_are_named():
    with pytest.raises(InputError, match="delta_rel"):
        _spectrum().__class__(freq_mhz=np.arange(1.0, 4.0), t_k=np.ones(3), sigma_k=np.ones(3),
                              delta_rel=np.ones(2))
    with pytest.raises(InputError, match="weights"):
        ObservedSpectrum(freq_mhz=np.arange(1.0, 4.0), t_k=np.ones(3), sigma_k=np.ones(3),
                         weights=np.array([1.0, np.nan, 1.0]))


def test_text_table_without_sigma_reads_as_fields(tmp_path):
    p = tmp_path / "s.txt"
    np.savetxt(p, np.column_stack([[60.0, 70.0, 80.0], [3000.0, 2000.0, 1500.0]]))
    fields = read_observed_fields(p)
    assert fields["sigma_k"] is None and fields["meta"]["source"] == str(p)
    with pytest.raises(InputError, match="no sigma column"):
        read_spectrum_data(p)
