import os

import pytest

from eorinfer.utils.io import atomic_write_text, atomic_write_with


def test_atomic_write_replaces(tmp_path):
    p = tmp_path / "x.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert os.listdir(tmp_path) == ["x.txt"]


def test_failed_writer_leaves_old_file(tmp_path):
    p = tmp_path / "x.nc"
    atomic_write_text(p, "old")

    def boom(tmp):
        tmp.write_text("half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write_with(p, boom)
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["x.nc"]


def test_load_netcdf_names_the_file(tmp_path):
    import numpy as np
    import xarray as xr

    from eorinfer.errors import InputError
    from eorinfer.utils.io import load_netcdf, write_netcdf

    with pytest.raises(InputError, match="design file .* does not exist"):
        load_netcdf(tmp_path / "nope.nc", "design file")
    bad = tmp_path / "bad.nc"
    bad.write_bytes(b"not netcdf at all")
    with pytest.raises(InputError, match="data file .* not a readable netCDF"):
        load_netcdf(bad, "data file")
    path = write_netcdf(xr.Dataset({"a": (("x",), np.arange(3.0))}), tmp_path / "ok.nc")
    np.testing.assert_array_equal(load_netcdf(path, "file")["a"].values, [0.0, 1.0, 2.0])
