"""The built-in default analysis: the quick start's main job (``eorinfer run`` with no file).

It needs no data and no network (the analytic sky; the paper's log-periodic element computed
with NEC through ``necpp`` and cached) and runs the whole chain in about a minute on two
cores: a 7 x 7 grid (d = 1.5 m) designed with the fast optimiser for a theta_b = 25 deg
Gaussian target on that element,
pruned, simulated at latitude 45 N for 10 days, a tanh 21 cm signal injected, and fitted by
both samplers with the foreground coefficients marginalised analytically (so the samplers
explore only the four free tanh parameters). ``models/default.toml`` holds exactly these
values (a test checks it); edit a copy of it to start your own analysis.

The grid is smaller than the paper's 13 x 13 (``models/paper_example.toml``) to keep the
quick start fast; its target beam is wider to match the smaller aperture (a 9 m array cannot
form a 15 deg beam at 50 MHz).
"""

from __future__ import annotations

import copy
import os
from typing import Any

from eorinfer.config import AnalysisConfig, config_from_dict, load_config

DEFAULT: dict[str, Any] = {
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


def default_dict() -> dict[str, Any]:
    """A deep copy of the raw default configuration (what ``models/default.toml`` holds)."""
    return copy.deepcopy(DEFAULT)


def default_config(overrides: list[str] | tuple[str, ...] = ()) -> AnalysisConfig:
    """The built-in default analysis, validated.

    Parameters
    ----------
    overrides : sequence of str
        ``section.key=value`` overrides.

    Returns
    -------
    AnalysisConfig
    """
    return config_from_dict(default_dict(), overrides)


def load_run_config(path: str | os.PathLike[str] | None,
                    overrides: list[str] | tuple[str, ...] = ()) -> AnalysisConfig:
    """A TOML analysis file, or the built-in default analysis when ``path`` is None."""
    if path is None:
        return default_config(overrides)
    return load_config(path, overrides)


def default_toml() -> str:
    """The text of ``models/default.toml`` (a comment header, then :data:`DEFAULT`)."""
    import tomli_w

    header = ("# Built-in default analysis: the quick start's main job (`eorinfer run` with no\n"
              "# file runs exactly this). No data, no network: the analytic sky (an\n"
              "# approximation of the Galactic synchrotron sky, labelled as such) and the\n"
              "# paper's log-periodic element (NEC, cached). Generated from\n"
              "# eorinfer.pipeline.defaults.DEFAULT; tests check the two agree. Copy and edit\n"
              "# it to start your own analysis.\n\n")
    return header + tomli_w.dumps(default_dict())
