"""The default cosmology's tables shipped with the package: current, exact, and used."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from eorinfer.signal import hmf, recombination
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY
from eorinfer.signal.shipped import shipped_paths
from eorinfer.utils.cache import load_arrays


def test_shipped_tables_are_current():
    paths = shipped_paths()
    # a missing file means the keys changed (package or table version): run
    # `python -m eorinfer.signal.shipped` (needs camb)
    assert all(p.is_file() for p in paths.values()), paths
    got = load_arrays(paths["hmf"], (*hmf._SPLINE_NAMES, "_key"))
    assert str(got.pop("_key")) == hmf.tables_cache_key(DEFAULT_COSMOLOGY, "camb")
    assert hmf._valid_arrays(got)
    for recipe in ("ares", "camb-growth"):
        got = load_arrays(paths[f"hmf_{recipe}"], (*hmf._SPLINE_NAMES, "_key"))
        assert str(got.pop("_key")) == hmf.tables_cache_key(DEFAULT_COSMOLOGY, "camb", recipe)
        assert hmf._valid_arrays(got)
    got = load_arrays(paths["dark_ages"], (*recombination._NAMES, "_key"))
    assert (str(got.pop("_key"))
            == recombination.history_cache_key(DEFAULT_COSMOLOGY, source="camb"))
    assert recombination._valid_arrays(got)
    assert len(list(paths["hmf"].parent.glob("*.npz"))) == 4  # no stale tables shipped


def test_shipped_dark_ages_equal_a_fresh_camb_build():
    pytest.importorskip("camb")
    fresh = recombination._build_arrays(DEFAULT_COSMOLOGY, 1e-8, "camb")
    got = load_arrays(shipped_paths()["dark_ages"], recombination._NAMES)
    # the shipped table was built on another machine (another CAMB/libm build): equal to
    # rounding, rtol 1e-12 (atol 1e-12 of the array's largest entry, for entries near zero),
    # not bit for bit
    for name in recombination._NAMES:
        np.testing.assert_allclose(got[name], fresh[name], rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(fresh[name])), err_msg=name)


def test_a_stale_shipped_table_is_detected_and_not_used(monkeypatch):
    """After a recipe change (version bump) the shipped files no longer match their keys: the
    currency check above fails, and the tables are not read (the user cache or a build is)."""
    monkeypatch.setattr(recombination, "CAMB_HISTORY_VERSION",
                        recombination.CAMB_HISTORY_VERSION + 1)
    monkeypatch.setattr(hmf, "CAMB_TABLE_VERSION", hmf.CAMB_TABLE_VERSION + 1)
    paths = shipped_paths()
    assert not any(p.is_file() for p in paths.values())
    # the files that are there carry their own (old) key, which no longer matches
    shipped = sorted(paths["hmf"].parent.glob("*.npz"))
    assert len(shipped) == 4
    current = [hmf.tables_cache_key(DEFAULT_COSMOLOGY, "camb", r) for r in hmf.HMF_RECIPES]
    for path in shipped:
        stored = str(load_arrays(path, ("_key",))["_key"])
        assert stored not in (*current, recombination.history_cache_key(DEFAULT_COSMOLOGY))


def test_first_run_on_an_empty_cache_uses_the_shipped_tables(tmp_path):
    code = ("import sys, io, contextlib\n"
            "from eorinfer.cli import main\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    rc = main(['signal', '--set', 'signal.model=physical', '--json'])\n"
            "print(rc, 'scipy' in sys.modules, 'camb' in sys.modules)\n"
            "print(buf.getvalue())\n")
    env = {**os.environ, "EORINFER_CACHE": str(tmp_path / "empty")}
    env.pop("EORINFER_NO_CACHE", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split("\n", 1)
    rc, scipy_loaded, camb_loaded = out[0].split()
    assert rc in ("0", "None") and scipy_loaded == "False" and camb_loaded == "False"
    res = json.loads(out[1])
    # ARES's default model (turning point C of the physical model's own tests)
    nu_c, t_c = res["turning_points"]["C"]
    assert 60 < nu_c < 80 and -250 < t_c < 0
    # nothing was built, so nothing was written to the user cache
    assert not any((tmp_path / "empty").rglob("*.npz"))
