"""Are the samplers' MC errors right on the station-beam data? Their scatter over seeds.

Usage::

    eorinfer run models/paper_example.toml --out RUN --no-plots \\
        --set 'run.stages=["design","prune","simulate","inject"]'      # the data, once
    python benchmarks/calibrate_station_beam.py --run RUN --seeds 10 \\
        [--samplers referee,emcee,dynesty] [--first-seed 100] [--out RUN/calibration.json]

Reads the data of one run (``RUN/fit/observed.nc`` or ``RUN/data.nc``) and the configuration
that made it (``config_complete.toml`` beside it), rebuilds the likelihood and priors
(:func:`eorinfer.pipeline.problem.build_problem`) and runs each sampler with the
configuration's own settings (:func:`eorinfer.samplers.factory.from_config`) for sampler seeds
``first_seed, first_seed + 1, ...``, every (sampler, seed) an independent run on the same data.
Each finished run is written to the JSON file ``--out`` at once (its per-parameter mean, sd,
5 % and 95 % quantiles, their quoted MC errors, :func:`eorinfer.results.agreement.errors_of`,
and its verdict, Pareto k, Kish ESS, ln Z and wall time), so that a rerun resumes.

Printed per sampler, statistic and parameter: the ratio r = sd over seeds (ddof 1) of the
estimate / mean quoted MC error. Calibrated errors give r = 1, with a sampling error of about
r / sqrt(2 (N - 1)) for N seeds. Then the agreement of the samplers' seed-means,
z = (mean_a - mean_b) / sqrt(s_a^2 / N_a + s_b^2 / N_b) from the observed scatters s, and the
share of dynesty's sampler time spent in its post-run MC-error replicates
(``[sampler.dynesty.advanced] mcse_replicates``; the replicate function is timed as it runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

STATS = ("mean", "sd", "q05", "q95")
BAND = (0.8, 1.25)


def _data_files(run: Path) -> tuple[Path, Path]:
    """(spectrum, config_complete.toml) of a run folder, its fit folder or a fit folder."""
    for folder, name in ((run / "fit", "observed.nc"), (run, "observed.nc"), (run, "data.nc")):
        if (folder / name).is_file() and (folder / "config_complete.toml").is_file():
            return folder / name, folder / "config_complete.toml"
    sys.exit(f"calibrate_station_beam: no observed.nc / data.nc with config_complete.toml "
             f"in {run} or {run / 'fit'}")


def _timed_replicates() -> dict[str, float]:
    """Time :func:`eorinfer.samplers.dynesty.replicate_errors` (the real call) as it runs.

    Returns
    -------
    dict
        ``{"s": seconds spent in it so far, "n": replicates drawn}``, updated in place.
    """
    from eorinfer.samplers import dynesty as dy

    clock = {"s": 0.0, "n": 0.0}
    inner: Callable[..., Any] = getattr(dy.replicate_errors, "__wrapped__", dy.replicate_errors)

    def timed(res: Any, names: Any, n_rep: int, seed: int,
              **kw: Any) -> dict[str, dict[str, float]]:
        t0 = time.perf_counter()
        try:
            return inner(res, names, n_rep, seed, **kw)
        finally:
            clock["s"] += time.perf_counter() - t0
            clock["n"] += n_rep

    timed.__wrapped__ = inner  # type: ignore[attr-defined]
    dy.replicate_errors = timed
    return clock


def one_run(name: str, seed: int, cfg: Any, prob: Any) -> dict[str, Any]:
    """Run sampler ``name`` once with ``seed``; its summaries, quoted errors and verdict.

    Parameters
    ----------
    name : str
        ``"emcee"``, ``"dynesty"`` or ``"referee"``.
    seed : int
    cfg : AnalysisConfig
        The run's resolved configuration (its ``[sampler]`` section is used as it is).
    prob : Problem
        The likelihood and priors of the data.

    Returns
    -------
    dict
        ``stats``: parameter -> statistic -> value (parameter units); ``errors``: the same
        layout, the quoted MC errors; ``converged``, ``wall_s`` (outside wall time, s),
        ``sampler_wall_s`` (the sampler's own ``meta["wall_s"]``), ``kish_ess``,
        ``pareto_k``, ``logz``, ``logzerr``, ``n_calls`` and for dynesty ``replicate_s``
        (s in the MC-error replicates) and ``mcse_replicates``, for the referee
        ``delta_errors`` (its delta-method errors alone, without the runs' spread).
    """
    from eorinfer.results.agreement import errors_of
    from eorinfer.results.mcse import importance_mcse, point_statistics
    from eorinfer.samplers.factory import from_config

    clock = _timed_replicates() if name == "dynesty" else None
    sampler = from_config(name, cfg.sampler)
    t0 = time.perf_counter()
    res = sampler.run(prob.likelihood, prob.priors, seed=seed)
    wall = time.perf_counter() - t0
    errs = errors_of(res)
    stats = {n: point_statistics(res.samples[:, j], res.weights)
             for j, n in enumerate(res.param_names)}
    meta = res.meta
    out: dict[str, Any] = {
        "sampler": name, "seed": seed, "stats": stats, "errors": errs,
        "converged": bool(meta.get("converged")), "wall_s": wall,
        "sampler_wall_s": float(meta.get("wall_s", np.nan)),
        "kish_ess": float(meta.get("kish_ess", np.nan)),
        "pareto_k": float(meta.get("pareto_k", np.nan)),
        "logz": float(res.logz), "logzerr": float(res.logzerr),
        "n_calls": int(meta.get("n_calls", 0)), "mcse_method": str(meta.get("mcse_method", ""))}
    if name == "referee":  # the delta-method part alone, before the runs' spread is maxed in
        out["delta_errors"] = {n: importance_mcse(res.samples[:, j], res.weights)
                               for j, n in enumerate(res.param_names)}
    if clock is not None:
        out["replicate_s"] = clock["s"]
        out["mcse_replicates"] = int(clock["n"])
    return out


def _load(path: Path) -> dict[str, Any]:
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    return {"runs": {}}


def _save(path: Path, book: dict[str, Any]) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(book, indent=1, sort_keys=True), encoding="utf-8")
    os.replace(tmp, path)


def ratio_table(runs: Sequence[dict[str, Any]], names: Sequence[str], key: str = "errors"
                ) -> dict[str, dict[str, tuple[float, float]]]:
    """Per statistic and parameter: (sd over seeds / mean quoted error, its sampling error).

    Parameters
    ----------
    runs : sequence of dict
        :func:`one_run` records of one sampler (at least 2).
    names : sequence of str
    key : str
        Which quoted errors: ``"errors"`` (the published ones) or ``"delta_errors"``.

    Returns
    -------
    dict
        ``statistic -> parameter -> (ratio, ratio / sqrt(2 (N - 1)))``.
    """
    n = len(runs)
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for s in STATS:
        out[s] = {}
        for p in names:
            est = np.array([r["stats"][p][s] for r in runs])
            err = np.array([r[key][p][s] for r in runs])
            ratio = float(np.std(est, ddof=1) / np.mean(err)) if np.mean(err) > 0 else np.inf
            out[s][p] = (ratio, ratio / np.sqrt(2.0 * (n - 1)))
    return out


def seed_mean_agreement(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]],
                        names: Sequence[str]) -> dict[str, dict[str, float]]:
    """z of the difference of two samplers' seed-means, from their observed scatters.

    Returns
    -------
    dict
        ``statistic -> parameter -> z``.
    """
    out: dict[str, dict[str, float]] = {}
    for s in STATS:
        out[s] = {}
        for p in names:
            xa = np.array([r["stats"][p][s] for r in a])
            xb = np.array([r["stats"][p][s] for r in b])
            var = np.var(xa, ddof=1) / xa.size + np.var(xb, ddof=1) / xb.size
            out[s][p] = float((xa.mean() - xb.mean()) / np.sqrt(var)) if var > 0 else 0.0
    return out


def _offset(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]], p: str, s: str) -> str:
    """The difference of two seed-means in units of each sampler's mean quoted error."""
    diff = (np.mean([r["stats"][p][s] for r in a]) - np.mean([r["stats"][p][s] for r in b]))
    ea = np.mean([r["errors"][p][s] for r in a])
    eb = np.mean([r["errors"][p][s] for r in b])
    return f"{diff / ea:+.1f} / {diff / eb:+.1f} quoted errors"


def _cell(ratio: float) -> str:
    """One table cell: the ratio, starred outside :data:`BAND`."""
    return f"{ratio:8.2f}" + (" " if BAND[0] <= ratio <= BAND[1] else "*")


def _print_runs(name: str, runs: Sequence[dict[str, Any]]) -> None:
    walls = [r["wall_s"] for r in runs]
    conv = sum(r["converged"] for r in runs)
    extra = ""
    if name == "referee":
        ks = [r["pareto_k"] for r in runs]
        ess = [r["kish_ess"] for r in runs]
        extra = (f", Pareto k {min(ks):.2f}-{max(ks):.2f}, Kish ESS "
                 f"{min(ess):.0f}-{max(ess):.0f}")
    if name == "dynesty" and all("replicate_s" in r for r in runs):
        share = [r["replicate_s"] / r["wall_s"] for r in runs]
        extra = (f", MC-error replicates ({runs[0]['mcse_replicates']}) "
                 f"{100 * min(share):.1f}-{100 * max(share):.1f} % of its wall time "
                 f"({np.mean([r['replicate_s'] for r in runs]):.1f} s per run)")
    print(f"{name}: {len(runs)} seeds ({', '.join(str(r['seed']) for r in runs)}), "
          f"{conv} converged, wall {min(walls):.0f}-{max(walls):.0f} s{extra}")
    if np.isfinite(runs[0]["logz"]) and len(runs) > 1:
        lz = np.array([r["logz"] for r in runs])
        print(f"  ln Z: mean {lz.mean():.3f}, sd over seeds {lz.std(ddof=1):.3f} / mean error "
              f"{np.mean([r['logzerr'] for r in runs]):.3f}")


def report(book: dict[str, Any], names: Sequence[str]) -> None:
    """Print the ratio tables, the seed-mean agreement and the timings of ``book``."""
    by: dict[str, list[dict[str, Any]]] = {}
    for rec in sorted(book["runs"].values(), key=lambda r: (r["sampler"], r["seed"])):
        by.setdefault(rec["sampler"], []).append(rec)
    width = max(len(p) for p in names)
    for name, runs in by.items():
        _print_runs(name, runs)
        if len(runs) < 2:
            continue
        keys = ["errors"] + (["delta_errors"] if all("delta_errors" in r for r in runs) else [])
        for key in keys:
            tab = ratio_table(runs, names, key)
            what = "quoted error" if key == "errors" else "delta-method error alone"
            print(f"  sd over seeds / mean {what} (+- {1 / np.sqrt(2 * (len(runs) - 1)):.2f}"
                  f" relative); * outside {BAND[0]}-{BAND[1]}")
            print("  " + " " * width + "".join(f"{s:>9}" for s in STATS))
            for p in names:
                print(f"  {p:<{width}}" + "".join(_cell(tab[s][p][0]) for s in STATS))
    done = [n for n, r in by.items() if len(r) >= 2]
    for i, a in enumerate(done):
        for b in done[i + 1:]:
            z = seed_mean_agreement(by[a], by[b], names)
            worst = max((abs(z[s][p]), s, p) for s in STATS for p in names)
            big = [f"{p} {s} {z[s][p]:+.1f} ({_offset(by[a], by[b], p, s)})"
                   for s in STATS for p in names if abs(z[s][p]) > 3]
            print(f"seed-means {a} vs {b}: max |z| {worst[0]:.1f} ({worst[2]} {worst[1]}); "
                  f"|z| > 3: {', '.join(big) if big else 'none'}")
    print("seed-averaged estimates (+- scatter / sqrt N) [one run's mean quoted error]:")
    for s in STATS:
        for p in names:
            cells = []
            for name in done:
                m = np.array([r["stats"][p][s] for r in by[name]])
                e = np.mean([r["errors"][p][s] for r in by[name]])
                cells.append(f"{name} {m.mean():.4g} +- {m.std(ddof=1) / np.sqrt(m.size):.2g} "
                             f"[{e:.2g}]")
            print(f"  {s:>4} {p:<{width}}: " + "; ".join(cells))


def main(argv: list[str] | None = None) -> int:
    """The command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="an eorinfer run or fit folder")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--samplers", default="referee,emcee,dynesty")
    ap.add_argument("--out", type=Path, default=None,
                    help="checkpoint / results JSON (default RUN/calibration.json)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a configuration override (e.g. sampler.dynesty.advanced."
                         "mcse_replicates=2); a different set needs a different --out")
    ap.add_argument("--report-only", action="store_true", help="print the tables, run nothing")
    ap.add_argument("--read", type=Path, action="append", default=[],
                    help="another checkpoint JSON of the same data whose runs join the tables "
                         "(e.g. of a process that ran other samplers; repeatable)")
    args = ap.parse_args(argv)
    if args.seeds < 2:
        ap.error("--seeds: at least 2 (the scatter over seeds is the point)")

    from eorinfer.config import load_config
    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.pipeline.problem import build_problem

    data, conf = _data_files(args.run)
    out = args.out or args.run / "calibration.json"
    cfg = load_config(conf, list(args.set))
    prob = build_problem(cfg, read_spectrum_data(data, cfg))
    names = list(prob.priors.free_names)
    book = _load(out)
    if book.get("overrides", list(args.set)) != list(args.set):
        sys.exit(f"calibrate_station_beam: {out} holds runs with --set {book['overrides']}")
    book.update(data=str(data), overrides=list(args.set))
    print(f"data {data}; free parameters {', '.join(names)}; checkpoints in {out}", flush=True)
    samplers = [s.strip() for s in args.samplers.split(",") if s.strip()]
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for name in samplers:
            key = f"{name}/{seed}"
            if key in book["runs"] or args.report_only:
                continue
            rec = one_run(name, seed, cfg, prob)
            book["runs"][key] = rec
            _save(out, book)
            print(f"  {key}: converged {rec['converged']}, {rec['wall_s']:.0f} s, "
                  + ", ".join(f"{p} {rec['stats'][p]['mean']:.4g} +- "
                              f"{rec['errors'][p]['mean']:.2g}" for p in names), flush=True)
    for extra in args.read:
        other = _load(extra)
        if other.get("data") != book["data"] or other.get("overrides") != book["overrides"]:
            sys.exit(f"calibrate_station_beam: {extra} holds runs of other data or settings")
        book["runs"].update(other["runs"])
    report(book, names)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
