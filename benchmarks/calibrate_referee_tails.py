"""How many effective draws must a referee tail rest on for its quantile errors to hold?

Usage::

    python benchmarks/calibrate_referee_tails.py [--seeds 25] [--out tails.json]
    python benchmarks/calibrate_referee_tails.py --read a.json,b.json     # merge, no runs

A toy with a heavy tail running into a prior edge and exact quantiles: parameter ``a`` is a
Student t (df = 2, scale 1) truncated to its uniform prior [-3, 40] (the upper tail runs to
the edge at 40: its 95 % quantile is 6.47, 0.5 % of the mass lies beyond 20), ``b`` a unit
Gaussian on [-10, 10]. The referee (:class:`eorinfer.samplers.referee.ImportanceReferee`) runs
over seeds in several settings, from its defaults to deliberately thin proposals (a small prior
share, narrow components, one stage), with few to many draws, so that the draws beyond each
5 % and 95 % quantile carry tail ESS (:func:`eorinfer.results.mcse.tail_ess`) from a few to
hundreds. For every run with Pareto k <= 0.7 and every tail (2 parameters x q05, q95) it
records z = (estimate - exact) / quoted MC error and the tail's ESS.

Printed: per bin of tail ESS, the number of tails, rms(z) (1 for calibrated errors; its
sampling error about rms / sqrt(2 N)) and the share with |z| > 3; then the smallest bin edge
from which every bin's rms(z) is at most 1.25 (the referee's ``TAIL_ESS_MIN`` is chosen from
it: docs/inference.md, "The referee's tails").
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

DF, LO, HI = 2.0, -3.0, 40.0
SETTINGS: dict[str, dict[str, Any]] = {
    "default-300": {"n_draws": 300},
    "default-1000": {"n_draws": 1000},
    "default-4000": {"n_draws": 4000},
    "thin-500": {"n_draws": 500, "prior_share": 0.02, "widen": 0.6, "n_stages": 1},
    "thin-2000": {"n_draws": 2000, "prior_share": 0.02, "widen": 0.6, "n_stages": 1},
    "thin-8000": {"n_draws": 8000, "prior_share": 0.02, "widen": 0.6, "n_stages": 1},
    "narrow-1000": {"n_draws": 1000, "prior_share": 0.05, "widen": 1.0, "n_stages": 2},
    "narrow-4000": {"n_draws": 4000, "prior_share": 0.05, "widen": 1.0, "n_stages": 2},
}
BINS = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0, np.inf)
N_SEARCH = 2000  # prior draws searched for the optimiser's starts (the toy is 2-d)


class HeavyTailToy:
    """ln L of the toy: Student t (df 2) in ``a`` times a unit Gaussian in ``b``."""

    param_names = ("a", "b")

    def log_likelihood(self, theta: np.ndarray) -> np.ndarray | float:
        """ln L at ``theta`` (2,) or (n, 2)."""
        th = np.atleast_2d(np.asarray(theta, float))
        v = stats.t.logpdf(th[:, 0], DF) + stats.norm.logpdf(th[:, 1])
        return float(v[0]) if np.ndim(theta) == 1 else v


def exact_quantiles() -> dict[str, dict[str, float]]:
    """The toy's exact 5 % and 95 % quantiles under its priors."""
    c0, c1 = stats.t.cdf(LO, DF), stats.t.cdf(HI, DF)
    a = {k: float(stats.t.ppf(c0 + p * (c1 - c0), DF)) for k, p in (("q05", 0.05),
                                                                     ("q95", 0.95))}
    return {"a": a, "b": {"q05": float(stats.norm.ppf(0.05)), "q95": float(stats.norm.ppf(0.95))}}


def priors() -> Any:
    """The toy's uniform priors."""
    from eorinfer.inference.priors import PriorSet, Uniform

    return PriorSet(("a", "b"), {"a": Uniform(LO, HI), "b": Uniform(-10.0, 10.0)})


def one_run(setting: str, seed: int) -> dict[str, Any]:
    """One referee run: its Pareto k and, per tail, the tail ESS and z against the truth."""
    from eorinfer.results.mcse import point_statistics, tail_ess
    from eorinfer.samplers.referee import ImportanceReferee

    truth = exact_quantiles()
    t0 = time.perf_counter()
    res = ImportanceReferee(n_search=N_SEARCH, ess_min=1.0, **SETTINGS[setting]).run(
        HeavyTailToy(), priors(), seed=seed)
    tails = []
    for j, name in enumerate(res.param_names):
        st = point_statistics(res.samples[:, j], res.weights)
        for key, ess in zip(("q05", "q95"), tail_ess(res.samples[:, j], res.weights),
                            strict=True):
            err = float(res.meta["mcse"][name][key])
            tails.append({"tail": f"{name}.{key}", "ess": ess, "err": err,
                          "z": (st[key] - truth[name][key]) / err if err > 0 else np.inf})
    return {"setting": setting, "seed": seed, "pareto_k": float(res.meta["pareto_k"]),
            "kish_ess": float(res.meta["kish_ess"]), "wall_s": time.perf_counter() - t0,
            "tails": tails}


def table(runs: list[dict[str, Any]], band_hi: float = 1.25) -> tuple[list[str], float]:
    """Lines of the per-bin table and the smallest ESS edge from which every bin is in band."""
    ok = [r for r in runs if r["pareto_k"] <= 0.7]
    ess = np.array([t["ess"] for r in ok for t in r["tails"]])
    z = np.array([t["z"] for r in ok for t in r["tails"]])
    lines = [f"{len(ok)} of {len(runs)} runs with Pareto k <= 0.7; {z.size} tails",
             "tail ESS bin   tails  rms(z)  +-    |z|>3"]
    rms = []
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        sel = (ess >= lo) & (ess < hi)
        if not np.any(sel):
            rms.append(np.nan)
            continue
        r = float(np.sqrt(np.mean(z[sel] ** 2)))
        rms.append(r)
        big = 100 * np.mean(np.abs(z[sel]) > 3)
        lines.append(f"[{lo:5.0f}, {hi:5.0f})  {sel.sum():5d}  {r:6.2f}  "
                     f"{r / np.sqrt(2 * sel.sum()):4.2f}  {big:4.1f} %")
    edge = np.inf
    for i in range(len(rms) - 1, -1, -1):
        if np.isnan(rms[i]):
            continue
        if rms[i] > band_hi:
            break
        edge = BINS[i]
    lines.append(f"smallest tail ESS from which every bin has rms(z) <= {band_hi}: {edge:g}")
    return lines, float(edge)


def main(argv: list[str] | None = None) -> None:
    """Run or read the calibration (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=25)
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--out", type=Path, default=None, help="JSON file of the runs (resumed)")
    ap.add_argument("--read", default=None, help="comma-separated JSON files to merge, no runs")
    args = ap.parse_args(argv)
    book: dict[str, Any] = {}
    if args.read:
        for f in args.read.split(","):
            book.update(json.loads(Path(f).read_text(encoding="utf-8")))
    else:
        if args.out is not None and args.out.is_file():
            book = json.loads(args.out.read_text(encoding="utf-8"))
        for setting in args.settings.split(","):
            for seed in range(args.seeds):
                key = f"{setting}/{seed}"
                if key not in book:
                    book[key] = one_run(setting, seed)
                    if args.out is not None:
                        args.out.write_text(json.dumps(book), encoding="utf-8")
            print(f"{setting}: done ({args.seeds} seeds)", flush=True)
    lines, _ = table(list(book.values()))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
