"""``eorinfer signal``: evaluate a global 21 cm model, print it (or JSON) and plot it.

Examples
--------
``eorinfer signal --model tanh --set J0=5 --freqs 40:200:1 --json``
``eorinfer signal --model physical --plot signal.png``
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
from eorinfer.cli.common import log, print_json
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
                    "tau_e.")
    parser.add_argument("--model", default="physical", metavar="NAME",
                        help=f"one of {', '.join(SIGNAL_MODELS)} (default: physical)")
    parser.add_argument("--convention", default="ares", metavar="NAME",
                        help=f"physical-model convention: {', '.join(CONVENTIONS)} "
                             "(default: ares)")
    parser.add_argument("--set", dest="params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="set a model parameter, e.g. --set J0=5 (repeatable)")
    parser.add_argument("--freqs", default=DEFAULT_FREQS, metavar="START:STOP:STEP",
                        help=f"frequency grid in MHz, stop inclusive (default {DEFAULT_FREQS})")
    parser.add_argument("--parameterisation", default=None, choices=("direct", "xi"),
                        help="physical model: direct (T_min, f_star, N_lw, f_X, N_ion, f_esc) "
                             "or xi (T_min, xi_LW, xi_X, xi_UV)")
    parser.add_argument("--hmf", default=None, choices=("ST", "PS"),
                        help="physical model: halo mass function (default ST)")
    parser.add_argument("--nuisance", action="store_true",
                        help="tanh: add s_T, b_T, s_nu, b_nu (implied by --set of one of them)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--histories", action="store_true",
                        help="include the histories (z, J_alpha, T_K, ...) in the JSON")
    parser.add_argument("--describe", action="store_true",
                        help="list the model's parameters (default, unit, domain) and exit")
    parser.add_argument("--plot", metavar="FILE", default=None,
                        help="draw the spectrum and histories to FILE (.png, .pdf, .svg)")
    parser.set_defaults(func=run)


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


def parse_params(items: list[str]) -> dict[str, float]:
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
            raise ConfigError("--set", item, "NAME=VALUE, e.g. J0=5")
        try:
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"--set {name}", value, "a number") from None
    return out


def _jsonable_points(tp: dict[str, Any]) -> dict[str, list[float] | None]:
    return {k: (None if v is None else [float(v[0]), float(v[1])]) for k, v in tp.items()}


def _describe(model: Any, as_json: bool) -> int:
    table = model.describe()
    if as_json:  # JSON has no infinities: an unbounded side is null
        clean = {name: {k: (None if isinstance(v, float) and math.isinf(v) else v)
                        for k, v in d.items()} for name, d in table.items()}
        print_json({"model": model.name, "params": clean})
        return 0
    sys.stdout.write(f"{model.name}: {len(table)} parameters\n")
    for name, d in table.items():
        lo = "(" if d.get("open_lower") else "["
        hi = ")" if d.get("open_upper") else "]"
        domain = f"{lo}{d['lower']:g}, {d['upper']:g}{hi}"
        sys.stdout.write(f"  {name:>10s}  default {d['default']:<10.6g} {d['unit']:<15s} "
                         f"{domain:<14s} {d['doc']}\n")
    return 0


def run(args: argparse.Namespace) -> int:
    """Evaluate the model and print / plot the result."""
    t0 = time.perf_counter()
    if args.plot:
        from eorinfer.report.signal_plots import PLOT_FORMATS

        if Path(args.plot).suffix.lstrip(".").lower() not in PLOT_FORMATS:
            raise ConfigError("--plot", args.plot, "a file name ending in " +
                              ", ".join(f".{f}" for f in PLOT_FORMATS))
    freqs = parse_freqs(args.freqs)
    values = parse_params(args.params)
    kwargs: dict[str, Any] = {}
    if args.model == "tanh" and (args.nuisance or any(k in values for k in _TANH_NUISANCE)):
        kwargs["nuisance"] = True
    elif args.nuisance:
        raise ConfigError("--nuisance", True, "only with --model tanh")
    for flag, key in (("parameterisation", "parameterisation"), ("hmf", "hmf_model")):
        value = getattr(args, flag)
        if value is None:
            continue
        if args.model != "physical":
            raise ConfigError(f"--{flag}", value, "only with --model physical")
        kwargs[key] = value
    model = get_signal_model(args.model, convention=args.convention, **kwargs)
    t_built = time.perf_counter()
    if args.describe:
        return _describe(model, args.json)
    theta = model.theta_from(values)
    out = model.evaluate(freqs, theta)
    t_evaluated = time.perf_counter()
    params = {name: float(v) for name, v in zip(model.param_names, theta)}
    if args.plot:
        from eorinfer.report.signal_plots import plot_signal

        title = f"{args.model}" + (f" ({args.convention})" if args.model == "physical" else "")
        path = plot_signal(out, args.plot, title=title)
        log(f"wrote {path}")
    elapsed = time.perf_counter() - t0
    tp = _jsonable_points(out.turning_points)
    tables = getattr(model, "table_sources", None)  # "camb" or "builtin" (no-camb fallback)
    if args.json:
        payload: dict[str, Any] = {
            "model": args.model, "convention": args.convention, "params": params,
            "units": model.units, "freq_mhz": out.freq_mhz, "dtb_mk": out.dtb_mk,
            "turning_points": tp, "tau_e": out.tau_e, "eorinfer_version": __version__,
            "elapsed_s": elapsed, "build_s": t_built - t0, "evaluate_s": t_evaluated - t_built,
        }
        if tables is not None:
            payload["tables"] = tables
        if args.histories:
            payload["histories"] = out.histories
        print_json(payload)
        return 0
    w = sys.stdout.write
    w(f"model {args.model} ({args.convention}), {freqs.size} channels "
      f"{freqs[0]:g}-{freqs[-1]:g} MHz, {elapsed * 1e3:.1f} ms\n")
    for name, v in params.items():
        w(f"  {name:>10s} = {v:<12.6g} {model.units[name]}\n")
    for label, point in tp.items():
        text = "absent" if point is None else f"{point[0]:8.3f} MHz  {point[1]:9.3f} mK"
        w(f"  turning point {label}: {text}\n")
    if out.tau_e is not None:
        w(f"  tau_e = {out.tau_e:.5f}\n")
    if tables is not None:
        w("  tables: " + ", ".join(f"{k} from {v}" for k, v in tables.items()) + "\n")
    return 0
