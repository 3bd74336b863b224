"""The quick-start analysis: the defaults every configuration file starts from.

A TOML file means "the quick start plus these keys": :func:`eorinfer.config.load_config`
merges the file onto :data:`QUICK_START` (table by table, see :func:`merge_onto_quick_start`)
before the library defaults of the configuration classes fill in whatever neither sets. It is
also exactly what ``eorinfer run`` runs without a file and what ``eorinfer config`` prints
(``models/default.toml`` holds the same values; a test checks it).

The analysis needs no data and no network (the analytic sky; the paper's log-periodic element
computed with NEC through ``necpp`` and cached) and runs the whole chain in about a minute on
two cores: a 7 x 7 grid (d = 1.5 m) designed with the fast optimiser for a theta_b = 25 deg
Gaussian target on that element, pruned, simulated at latitude 45 N for 10 days, a tanh 21 cm
signal injected, and fitted by both samplers with the foreground coefficients marginalised
analytically (so the samplers explore only the four free tanh parameters).

The grid is smaller than the paper's 13 x 13 (``models/paper_example.toml``) to keep the quick
start fast; its target beam is wider to match the smaller aperture (a 9 m array cannot form a
15 deg beam at 50 MHz).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

QUICK_START: dict[str, Any] = {
    "name": "default",
    "freqs": {"start_mhz": 50.0, "stop_mhz": 110.0, "step_mhz": 1.0},
    "sky": {"nside": 32, "spectral_index": -2.7},
    "site": {"latitude_deg": 45.0},
    "beam": {"kind": "station", "element": "lpda"},
    "observation": {"integration_days": 10.0},
    "array": {"layout": "grid", "size": 7, "spacing_m": 1.5},
    "design": {"theta_b_deg": 25.0, "optimizer": "fast", "nside": 16, "workers": 1},
    "prune": {"strategy": "greedy", "order": "paper"},
    "signal": {"model": "tanh", "params": {}},
    "foreground": {"model": "logpoly", "degree": 7},
    "noise": {"inject": True, "seed": 1},
    "likelihood": {"marginalise_foreground": True},
    "priors": {
        "J0": {"dist": "uniform", "min": 1.0, "max": 50.0},
        "zJ": {"dist": "uniform", "min": 14.0, "max": 26.0},
        "dzJ": {"dist": "fixed", "value": 3.0},
        "T0": {"dist": "loguniform", "min": 100.0, "max": 10000.0},
        "zT": {"dist": "uniform", "min": 4.0, "max": 14.0},
        "dzT": {"dist": "fixed", "value": 4.0},
        "x0": {"dist": "fixed", "value": 1.0},
        "zx": {"dist": "fixed", "value": 10.0},
        "dzx": {"dist": "fixed", "value": 2.0},
        "foreground": {"dist": "smooth_foreground", "width": 1.0},
    },
    "sampler": {"name": "both", "seed": 42, "progress": True,
                "emcee": {"walkers": 12, "steps": 8000, "start": "widened", "moves": "de"},
                "dynesty": {"nlive": 400, "dlogz": 0.5}},
    "compare": {"degrees": [3, 5, 7, 8], "signal_models": ["none", "tanh", "gaussian"],
                "seeds": [1, 2], "sampler": {"dynesty": {"nlive": 100}},
                "priors": {"gaussian": {
                    "A": {"dist": "uniform", "min": -400.0, "max": 0.0},
                    "nu0": {"dist": "uniform", "min": 55.0, "max": 100.0},
                    "sigma": {"dist": "uniform", "min": 2.0, "max": 30.0},
                    "b": {"dist": "fixed", "value": 0.0}}}},
    "sbc": {"n": 100, "samplers": ["emcee", "dynesty"]},
}
"""The quick-start analysis as raw nested tables (what ``models/default.toml`` holds)."""

_PRIOR_TABLES: tuple[tuple[str, ...], ...] = (("priors",), ("compare", "priors", "*"))
"""Tables whose entries are whole priors: a file's prior replaces the quick start's."""


def quick_start_dict() -> dict[str, Any]:
    """A deep copy of :data:`QUICK_START`."""
    return copy.deepcopy(QUICK_START)


def _is_prior_table(path: tuple[str, ...]) -> bool:
    return any(len(p) == len(path) and all(a in ("*", b) for a, b in zip(p, path, strict=True))
               for p in _PRIOR_TABLES)


def _merge(base: Mapping[str, Any], over: Mapping[str, Any],
           path: tuple[str, ...]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    prior_table = _is_prior_table(path)
    for key, value in over.items():
        below = out.get(key)
        if isinstance(value, Mapping) and isinstance(below, Mapping) and not prior_table:
            out[key] = _merge(below, value, (*path, key))
        else:
            out[key] = copy.deepcopy(value)
    return out


def merge_onto_quick_start(raw: Mapping[str, Any]) -> dict[str, Any]:
    """A file's tables merged onto the quick start: what the file means.

    Tables merge key by key, recursively (``[array] size = 5`` changes only the size), except
    that one prior is one value: a ``[priors.<name>]`` or ``[compare.priors.<model>.<name>]``
    table given in the file replaces the quick start's prior of that name whole (so
    ``dist = "fixed", value = 3`` does not inherit the quick start's ``min`` and ``max``).
    Lists and plain values replace the quick start's. The quick start's 21 cm priors belong
    to its tanh model: a file that sets another ``signal.model`` keeps only the priors it gives
    itself (and the quick start's ``[priors.foreground]``), so a plug-in model's parameter named
    like a tanh one still gets its own prior or its declared bounds.

    Parameters
    ----------
    raw : mapping
        The file's nested tables (parsed TOML).

    Returns
    -------
    dict
        New nested tables; neither input is modified.
    """
    out = _merge(QUICK_START, raw, ())
    if out["signal"].get("model") != QUICK_START["signal"]["model"]:
        given = raw.get("priors", {}) if isinstance(raw.get("priors"), Mapping) else {}
        out["priors"] = {k: v for k, v in out["priors"].items()
                         if k in given or k == "foreground"}
    return out
