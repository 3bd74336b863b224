"""The precomputed tables shipped with the package (``eorinfer/tables/signal/``).

The sigma(M) / growth splines (:func:`eorinfer.signal.hmf.hmf_tables`, in its three recipes
``full``, ``ares`` and ``camb-growth``) and the dark-ages
history (:func:`eorinfer.signal.recombination.dark_ages_history`) of the default cosmology,
both built from CAMB, are stored with the package under the same keys as the user cache, so
that a default run needs neither camb nor the seconds it takes to build them. The keys include
the package and table versions: after changing either, regenerate (camb needed) with

    python -m eorinfer.signal.shipped

(a test checks that the shipped files are current and, with camb installed, equal fresh
builds).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eorinfer.signal import hmf, recombination
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY
from eorinfer.utils.cache import SHIPPED_TABLES, store_arrays


def shipped_paths() -> dict[str, Path]:
    """Where the default cosmology's tables are expected.

    Returns
    -------
    dict of str to pathlib.Path
        ``{"hmf": path, "hmf_ares": path, "hmf_camb-growth": path, "dark_ages": path}``
        (the HMF tables of the recipes ``full``, ``ares``, ``camb-growth``).
    """
    folder = SHIPPED_TABLES / "signal"
    return {"hmf": folder / f"{hmf.tables_cache_key(DEFAULT_COSMOLOGY)}.npz",
            **{f"hmf_{r}": folder / f"{hmf.tables_cache_key(DEFAULT_COSMOLOGY, 'camb', r)}.npz"
               for r in ("ares", "camb-growth")},
            "dark_ages": folder / f"{recombination.history_cache_key(DEFAULT_COSMOLOGY)}.npz"}


def refresh_shipped_tables() -> dict[str, Path]:
    """Rebuild the default cosmology's tables into the package folder; remove stale ones.

    Returns
    -------
    dict of str to pathlib.Path
        The files written.
    """
    paths = shipped_paths()
    folder = SHIPPED_TABLES / "signal"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.npz"):
        if old not in paths.values():
            old.unlink()
    for name, recipe in (("hmf", "full"), ("hmf_ares", "ares"),
                         ("hmf_camb-growth", "camb-growth")):
        tables = hmf._build_arrays(DEFAULT_COSMOLOGY, "camb", recipe)
        key = hmf.tables_cache_key(DEFAULT_COSMOLOGY, "camb", recipe)
        store_arrays(paths[name], {**{n: tables[n] for n in hmf._SPLINE_NAMES},
                                   "_key": np.str_(key)})
    hist = recombination._build_arrays(DEFAULT_COSMOLOGY, 1e-8, "camb")
    store_arrays(paths["dark_ages"], {
        **{n: hist[n] for n in recombination._NAMES},
        "_key": np.str_(recombination.history_cache_key(DEFAULT_COSMOLOGY))})
    return paths


if __name__ == "__main__":
    for name, path in refresh_shipped_tables().items():
        print(f"{name}: {path}")
