"""The default cosmology's tables shipped with the package: current, exact, and used."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from eorinfer.signal import hmf, recombination
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY
from eorinfer.signal.shipped import shipped_paths
from eorinfer.utils.cache import load_arrays


def test_shipped_tables_are_current_and_equal_fresh_builds():
    paths = shipped_paths()
    # a missing file means the keys changed (package or table version): run
    # `python -m eorinfer.signal.shipped`
    assert all(p.is_file() for p in paths.values()), paths
    fresh_hmf = hmf._build_arrays(DEFAULT_COSMOLOGY)
    got = load_arrays(paths["hmf"], (*hmf._SPLINE_NAMES, "_key"))
    assert str(got["_key"]) == hmf.tables_cache_key(DEFAULT_COSMOLOGY)
    for name in hmf._SPLINE_NAMES:
        np.testing.assert_array_equal(got[name], fresh_hmf[name])
    fresh_hist = recombination._build_arrays(DEFAULT_COSMOLOGY, 1e-8)
    got = load_arrays(paths["dark_ages"], (*recombination._NAMES, "_key"))
    for name in recombination._NAMES:
        np.testing.assert_array_equal(got[name], fresh_hist[name])
    assert len(list(paths["hmf"].parent.glob("*.npz"))) == 2  # no stale tables shipped


def test_first_run_on_an_empty_cache_uses_the_shipped_tables(tmp_path):
    code = ("import sys, io, contextlib\n"
            "from eorinfer.cli import main\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    rc = main(['signal', '--model', 'physical', '--json'])\n"
            "print(rc, 'scipy' in sys.modules)\n"
            "print(buf.getvalue())\n")
    env = {**os.environ, "EORINFER_CACHE": str(tmp_path / "empty")}
    env.pop("EORINFER_NO_CACHE", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split("\n", 1)
    rc, scipy_loaded = out[0].split()
    assert rc in ("0", "None") and scipy_loaded == "False"
    res = json.loads(out[1])
    # ARES's default model (turning point C of the physical model's own tests)
    nu_c, t_c = res["turning_points"]["C"]
    assert 60 < nu_c < 80 and -250 < t_c < 0
    # nothing was built, so nothing was written to the user cache
    assert not any((tmp_path / "empty").rglob("*.npz"))
