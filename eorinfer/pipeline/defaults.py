"""The built-in default analysis: the quick start's main job (``eorinfer run`` with no file).

The values live in :mod:`eorinfer.config.quickstart` (the configuration layer, so that
:func:`eorinfer.config.load_config` can start every TOML file from them): a file means "this
analysis plus the file's keys", and ``eorinfer config FILE`` prints what runs. It needs no data
and no network (the analytic sky; the paper's log-periodic element computed with NEC through
``necpp`` and cached) and runs the whole chain in about a minute on two cores: a 7 x 7 grid
(d = 1.5 m) designed with the fast optimiser for a theta_b = 25 deg Gaussian target on that
element, pruned, simulated at latitude 45 N for 10 days, a tanh 21 cm signal injected, and
fitted by both samplers with the foreground coefficients marginalised analytically (so the
samplers explore only the four free tanh parameters). ``models/default.toml`` holds exactly
these values (a test checks it); edit a copy of it to start your own analysis, or write only
the keys that differ.

The grid is smaller than the paper's 13 x 13 (``models/paper_example.toml``) to keep the
quick start fast; its target beam is wider to match the smaller aperture (a 9 m array cannot
form a 15 deg beam at 50 MHz).
"""

from __future__ import annotations

import os
from typing import Any

from eorinfer.config import AnalysisConfig, config_from_dict, load_config
from eorinfer.config.quickstart import QUICK_START, quick_start_dict

DEFAULT: dict[str, Any] = QUICK_START
"""The quick-start analysis (:data:`eorinfer.config.quickstart.QUICK_START`, the same object)."""


def default_dict() -> dict[str, Any]:
    """A deep copy of the raw default configuration (what ``models/default.toml`` holds)."""
    return quick_start_dict()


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
    """The configuration a command runs: the quick start plus a TOML file's keys.

    Parameters
    ----------
    path : path or None
        TOML file, merged onto the quick-start analysis (see
        :func:`eorinfer.config.load_config`); None gives the quick start itself.
    overrides : sequence of str
        ``section.key=value`` overrides, applied after the merge.

    Returns
    -------
    AnalysisConfig
        The same whether a command runs it or ``eorinfer config`` prints it.
    """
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
