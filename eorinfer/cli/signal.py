"""``eorinfer signal``: evaluate a global 21 cm model, print it (or JSON) and plot it.

Examples
--------
``eorinfer signal --set signal.model=tanh --param J0=5 --freqs 40:200:1 --json``
``eorinfer signal --out chains/signal`` (writes ``signal.json`` and ``signal.png``)
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer._version import __version__
from eorinfer.cli.common import (
    add_command_arguments,
    claim,
    log,
    print_json,
)
from eorinfer.errors import ConfigError
from eorinfer.signal.registry import CONVENTIONS, SIGNAL_MODELS, get_signal_model

DEFAULT_FREQS = "40:200:1"
_TANH_NUISANCE = ("s_T", "b_T", "s_nu", "b_nu")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``signal`` sub-command."""
    parser = subparsers.add_parser(
        "signal", help="evaluate a global 21 cm model (spectrum, turning points, histories)",
        description="Evaluate a global 21 cm signal model on a frequency grid and report "
                    "delta T_b (mK), the turning points B, C, D and, for the physical model, "
                    "tau_e. The model is the [signal] section of CONFIG (without CONFIG: "
                    "the physical model, ares convention); change it with --set, e.g. "
                    f"--set signal.model=tanh (one of {', '.join(SIGNAL_MODELS)}, an "
                    "installed eorinfer.signal_models entry point, or package.module:Name), "
                    f"signal.convention ({', '.join(CONVENTIONS)}), signal.nuisance=true "
                    "(tanh), signal.parameterisation=xi and signal.hmf_model=PS (physical).")
    add_command_arguments(parser, plots=True, out_default=None)
    parser.add_argument("--param", dest="params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="set a model parameter, e.g. --param J0=5 (repeatable; over "
                             "signal.params of the configuration)")
    parser.add_argument("--freqs", default=DEFAULT_FREQS, metavar="START:STOP:STEP",
                        help=f"frequency grid in MHz, stop inclusive (default {DEFAULT_FREQS})")
    parser.add_argument("--histories", action="store_true",
                        help="include the histories (z, J_alpha, T_K, ...) in the JSON")
    parser.add_argument("--describe", action="store_true",
                        help="list the model's parameters (default, unit, domain) and exit")
    parser.set_defaults(func=run)


def signal_settings(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, str]]:
    """The [signal] settings of the command, and the option to name in an error of each.

    Without CONFIG and with ``--set`` keys of [signal] only, the configuration package is
    not loaded (it costs ~0.1 s): the values are read as TOML like every override.

    Returns
    -------
    settings : dict
        ``model``, ``convention``, ``params``, ``nuisance``, ``parameterisation``,
        ``hmf_model``.
    names : dict
        Setting -> the key to name in an error (``signal.<key>``).

    Raises
    ------
    InputError
        On ``--set NAME=VALUE`` of a model parameter (``--param`` since 0.2.0).
    """
    names = {k: f"signal.{k}" for k in _DEFAULTS}
    _refuse_parameter_sets(args.overrides)
    config_sets = list(args.overrides)
    if args.config is None and all(o.startswith("signal.") for o in config_sets):
        settings = {**_DEFAULTS, "params": {}}
        for text in config_sets:
            settings.update(_signal_override(text))
    else:
        from eorinfer.pipeline.defaults import load_run_config

        base = [] if args.config else ["signal.model=physical"]
        scfg = load_run_config(args.config, base + config_sets).signal
        settings = {k: getattr(scfg, k) for k in _DEFAULTS}
    settings["params"] = {**settings["params"], **parse_params(args.params, "--param")}
    return settings, names


def _refuse_parameter_sets(overrides: list[str]) -> None:
    """``--set NAME=VALUE`` of a model parameter (no section) is ``--param`` since 0.2.0.

    Raises
    ------
    InputError
        One line naming the replacement, e.g. ``use --param J0=5``.
    """
    from eorinfer.errors import InputError

    for item in overrides:
        key = item.partition("=")[0].strip()
        if "." not in key and key != "name":  # ``name`` is the one top-level setting
            use = f"--param {item}" if "=" in item else "--param NAME=VALUE"
            raise InputError(f"--set {item} for a model parameter was removed in 0.2.0; "
                             f"use {use}")


_DEFAULTS: dict[str, Any] = {"model": "physical", "convention": "ares", "params": {},
                             "nuisance": False, "parameterisation": "direct", "hmf_model": "ST"}


def _signal_override(text: str) -> dict[str, Any]:
    """One ``signal.<key>=<value>`` override, checked for its key and type."""
    from eorinfer.utils.overrides import parse_override

    path, value = parse_override(text)
    field = ".".join(path)
    if len(path) != 2 or path[1] not in _DEFAULTS:
        raise ConfigError(field, value, "a key of [signal]: " +
                          ", ".join(f"signal.{k}" for k in _DEFAULTS))
    name = path[1]
    want = dict if name == "params" else bool if name == "nuisance" else str
    if not isinstance(value, want) or (name == "params" and not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value.values())):
        raise ConfigError(field, value, {dict: "a table of numbers, e.g. {J0 = 5.0}",
                                         bool: "true or false", str: "a name"}[want])
    return {name: {k: float(v) for k, v in value.items()} if name == "params" else value}


def parse_freqs(text: str) -> FloatArray:
    """Inclusive grid from ``START:STOP:STEP`` (or ``START:STOP``, step 1) in MHz.

    Raises
    ------
    ConfigError
        If the text is malformed, START <= 0, STOP < START or STEP <= 0.
    """
    allowed = "START:STOP[:STEP] in MHz with 0 < START <= STOP and STEP > 0"
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ConfigError("--freqs", text, allowed) from None
    if len(values) == 2:
        values.append(1.0)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ConfigError("--freqs", text, allowed)
    start, stop, step = values
    if start <= 0 or stop < start or step <= 0:
        raise ConfigError("--freqs", text, allowed)
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 1_000_000:
        raise ConfigError("--freqs", text, "at most 1e6 channels")
    return start + step * np.arange(n)


def parse_params(items: list[str], flag: str = "--param") -> dict[str, float]:
    """``NAME=VALUE`` strings to a dictionary of floats.

    Raises
    ------
    ConfigError
        On a malformed item or a value that is not a number.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigError(flag, item, "NAME=VALUE, e.g. J0=5")
        try:
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"{flag} {name}", value, "a number") from None
    return out


def _jsonable_points(tp: dict[str, Any]) -> dict[str, list[float] | None]:
    return {k: (None if v is None else [float(v[0]), float(v[1])]) for k, v in tp.items()}


def _describe(model: Any, as_json: bool) -> int:
    from eorinfer.utils.registry import signals

    table = model.describe()
    available = {"builtin": list(signals.builtin_names()), "plugins": signals.plugins()}
    if as_json:  # JSON has no infinities: an unbounded side is null
        clean = {name: {k: (None if isinstance(v, float) and math.isinf(v) else v)
                        for k, v in d.items()} for name, d in table.items()}
        print_json({"model": model.name, "params": clean, "available": available})
        return 0
    plugins = "; ".join(f"{n} ({w})" for n, w in available["plugins"].items()) or "none"
    sys.stdout.write(f"signal models: {', '.join(available['builtin'])}; plug-ins "
                     f"(entry points {signals.group}, or 'package.module:Name'): {plugins}\n")
    sys.stdout.write(f"{model.name}: {len(table)} parameters\n")
    for name, d in table.items():
        lo = "(" if d.get("open_lower") else "["
        hi = ")" if d.get("open_upper") else "]"
        domain = f"{lo}{d['lower']:g}, {d['upper']:g}{hi}"
        sys.stdout.write(f"  {name:>10s}  default {d['default']:<10.6g} {d['unit']:<15s} "
                         f"{domain:<14s} {d['doc']}\n")
    return 0


def _model(settings: dict[str, Any], names: dict[str, str]) -> Any:
    """Build the model the settings name (errors name the option that set the value)."""
    model_name = settings["model"]
    kwargs: dict[str, Any] = {}
    if model_name == "tanh" and (settings["nuisance"]
                                 or any(k in settings["params"] for k in _TANH_NUISANCE)):
        kwargs["nuisance"] = True
    elif settings["nuisance"]:
        raise ConfigError(names["nuisance"], True, "only with signal.model = 'tanh'")
    for key in ("parameterisation", "hmf_model"):
        if model_name == "physical":
            kwargs[key] = settings[key]
        elif settings[key] != _DEFAULTS[key]:
            raise ConfigError(names[key], settings[key], "only with signal.model = 'physical'")
    return get_signal_model(model_name, convention=settings["convention"], **kwargs)


def _plot_path(args: argparse.Namespace) -> Path | None:
    """Where the figure goes: ``--out DIR/signal.png``, or nowhere."""
    if args.out and not args.no_plots:
        return Path(args.out) / "signal.png"
    return None


def run(args: argparse.Namespace) -> int:
    """Evaluate the model and print / plot / write the result."""
    t0 = time.perf_counter()
    plot_path = _plot_path(args)
    freqs = parse_freqs(args.freqs)
    settings, names = signal_settings(args)
    model = _model(settings, names)
    t_built = time.perf_counter()
    if args.describe:
        return _describe(model, args.json)
    theta = model.theta_from(settings["params"])
    out = model.evaluate(freqs, theta)
    t_evaluated = time.perf_counter()
    params = {name: float(v) for name, v in zip(model.param_names, theta)}
    if args.out:
        claim(args.out, "signal")
    files = []
    if plot_path is not None:
        from eorinfer.report.signal_plots import plot_signal

        title = settings["model"] + (f" ({settings['convention']})"
                                     if settings["model"] == "physical" else "")
        files.append(str(plot_signal(out, plot_path, title=title)))
    elapsed = time.perf_counter() - t0
    tp = _jsonable_points(out.turning_points)
    tables = getattr(model, "table_sources", None)  # "camb" or "builtin" (no-camb fallback)
    payload: dict[str, Any] = {
        "model": settings["model"], "convention": settings["convention"], "params": params,
        "units": model.units, "freq_mhz": out.freq_mhz, "dtb_mk": out.dtb_mk,
        "turning_points": tp, "tau_e": out.tau_e, "eorinfer_version": __version__,
        "elapsed_s": elapsed, "build_s": t_built - t0, "evaluate_s": t_evaluated - t_built,
    }
    if tables is not None:
        payload["tables"] = tables
    if args.histories:
        payload["histories"] = out.histories
    if args.out:
        files.append(str(_write_json(Path(args.out) / "signal.json",
                                     {**payload, "signal": settings})))
    if files and not args.quiet:
        log(f"wrote {', '.join(files)}")
    if args.json:
        print_json(payload)
        return 0
    _print_text(settings, freqs, elapsed, params, model.units, tp, out.tau_e, tables)
    return 0


def _write_json(path: Path, body: dict[str, Any]) -> Path:
    import json

    from eorinfer.utils.io import atomic_write_text
    from eorinfer.utils.jsonable import jsonable

    return atomic_write_text(path, json.dumps(jsonable(body), indent=1, allow_nan=False) + "\n")


def _print_text(settings: dict[str, Any], freqs: FloatArray, elapsed: float,
                params: dict[str, float], units: dict[str, str],
                tp: dict[str, list[float] | None], tau_e: float | None,
                tables: dict[str, str] | None) -> None:
    w = sys.stdout.write
    w(f"model {settings['model']} ({settings['convention']}), {freqs.size} channels "
      f"{freqs[0]:g}-{freqs[-1]:g} MHz, {elapsed * 1e3:.1f} ms\n")
    for name, v in params.items():
        w(f"  {name:>10s} = {v:<12.6g} {units[name]}\n")
    for label, point in tp.items():
        text = "absent" if point is None else f"{point[0]:8.3f} MHz  {point[1]:9.3f} mK"
        w(f"  turning point {label}: {text}\n")
    if tau_e is not None:
        w(f"  tau_e = {tau_e:.5f}\n")
    if tables is not None:
        w("  tables: " + ", ".join(f"{k} from {v}" for k, v in tables.items()) + "\n")
