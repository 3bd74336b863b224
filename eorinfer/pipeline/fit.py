"""The fit driver: configuration -> data -> likelihood and priors -> samplers -> files.

Output folder (default ``chains/<name>/fit/``):

- ``config_complete.toml``: the resolved configuration, with the resolved priors in
  ``[meta.resolved_priors]``;
- ``observed.nc``: the spectrum that was fitted (mock data with its truth);
- ``emcee.nc`` / ``dynesty.nc``: the results (arviz InferenceData,
  :mod:`eorinfer.products.result_io`);
- ``emcee.h5`` / ``dynesty.pkl``: checkpoints (resume);
- ``summary.csv``, ``comparison.csv`` / ``sampler_runs.csv`` / ``comparison.json`` (when both
  samplers ran), ``corner_<sampler>.png``, ``recovery.png``;
- ``verdicts.json``: every run's convergence verdict, the emcee-dynesty agreement verdict and,
  with ``sampler.referee.run``, the referee's figures (``referee.nc``) and each sampler's agreement
  with it (:func:`verdicts`);
- with ``sampler.remedy = "rerun"`` and a failed agreement, the sampler with the worse
  diagnostics is rerun once, stronger, and its first run kept as ``<sampler>_first.nc``.

A finished run (its ``<sampler>.nc`` exists) is never overwritten unless ``force``; with
``resume`` it is read back, and an interrupted one continues from its checkpoint. Resuming
in a folder made with another configuration is refused.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.config import AnalysisConfig, check_same_config, write_config_complete
from eorinfer.errors import ConfigError, InputError
from eorinfer.pipeline.checks import check_sampling
from eorinfer.pipeline.observed_data import mock_data, read_spectrum_data
from eorinfer.pipeline.problem import Problem, build_problem
from eorinfer.products.design import DesignProduct
from eorinfer.products.observed import ObservedSpectrum, write_observed_spectrum
from eorinfer.products.result import Result
from eorinfer.samplers.factory import from_config, result_stem, run_checked
from eorinfer.utils.console import progress_log
from eorinfer.utils.outdir import default_outdir, prepare_outdir
from eorinfer.utils.provenance import config_hash

SAMPLERS = ("emcee", "dynesty")
CHECKPOINTS = {"emcee": "emcee.h5", "dynesty": "dynesty.pkl"}


def _sampler_names(sampler: str) -> tuple[str, ...]:
    if sampler == "both":
        return SAMPLERS
    if sampler not in SAMPLERS:
        from eorinfer.utils.registry import samplers

        samplers.validate(sampler, also=("both",))  # a plug-in adapter, checked
    return (sampler,)


def _seed_offset(name: str) -> int:
    return SAMPLERS.index(name) if name in SAMPLERS else len(SAMPLERS)


def prepare_fit_folder(cfg: AnalysisConfig, outdir: Path, names: tuple[str, ...], *,
                       resume: bool, force: bool, problem_digest: str | None = None) -> None:
    """Apply the overwrite / resume rules (see the module docstring).

    ``problem_digest``: the fingerprint digest of a Python-built problem (None: the
    configuration's problem); a folder made for another problem is refused.
    """
    stale = [f for name in names for f in (f"{result_stem(name)}.nc", CHECKPOINTS.get(name))
             if f]
    prepare_outdir(outdir, force=force, start_over=[*stale, "config_complete.toml", "observed.nc"],
                   check=lambda folder: _check_fit_folder(cfg, folder, names, resume,
                                                          problem_digest))


def _check_fit_folder(cfg: AnalysisConfig, outdir: Path, names: tuple[str, ...],
                      resume: bool, problem_digest: str | None = None) -> None:
    """Raise if ``outdir`` holds another configuration or problem, or an unasked-for rerun."""
    check_same_config(cfg, outdir)
    _check_problem_folder(outdir, problem_digest)
    finished = [n for n in names if (outdir / f"{result_stem(n)}.nc").is_file()]
    if finished and not resume:
        raise InputError(f"{outdir} already holds a finished {finished[0]} run; use --resume "
                         "to reuse it, --force to start over, or another --out")


def _check_problem_folder(outdir: Path, digest: str | None) -> None:
    """Raise if ``outdir`` holds the runs of another problem (``digest`` None: the config's)."""
    from eorinfer.config import read_config_complete

    p = outdir / "config_complete.toml"
    if not p.is_file():
        return
    _, meta = read_config_complete(p)
    had = (meta.get("problem") or {}).get("digest")
    if had != digest:
        made = f"a Python-built problem (fingerprint {had})" if had else "its configuration"
        want = (f"the runs of this problem (fingerprint {digest})" if digest else
                "the runs of this configuration's problem")
        raise ConfigError(str(p), f"made for {made}", f"{want}; use another --out folder, "
                          "or --force to start over")


def fit(cfg: AnalysisConfig | None = None, sampler: str = "both",
        outdir: str | os.PathLike[str] | None = None, *, resume: bool = False,
        force: bool = False, data: ObservedSpectrum | None = None,
        data_path: str | os.PathLike[str] | None = None, plots: bool = True,
        progress: bool | None = None, design: DesignProduct | None = None,
        problem: Problem | None = None) -> dict[str, Result]:
    """Fit a configuration, or a :class:`~eorinfer.Problem`, and write every output file.

    The design of a station beam is an input here (``design``, ``design.file`` or a
    ``design.nc`` already in ``<outdir>/design``), never run: ``eorinfer design`` makes one,
    ``eorinfer run`` makes one and passes it.

    Parameters
    ----------
    cfg : AnalysisConfig, optional
        Resolved configuration (default: the quick start,
        :func:`eorinfer.pipeline.defaults.default_config`). With ``problem`` only its sampler
        settings (``[sampler]``: names' settings, seed, referee, remedy, progress, pool) and
        ``name`` are used.
    sampler : {"emcee", "dynesty", "both"}
    outdir : path, optional
        Default ``chains/<cfg.name>/fit``.
    resume : bool
        Reuse finished runs and continue interrupted ones.
    force : bool
        Delete earlier results and checkpoints of these samplers first.
    data : ObservedSpectrum, optional
        The spectrum to fit (default: ``data.file`` of the configuration, else
        ``observed.nc`` when resuming, else :func:`mock_data`).
    data_path : path, optional
        Read the spectrum from this file instead (overrides ``data.file``; text or netCDF,
        :func:`eorinfer.pipeline.measured_data.load_measured`).
    plots : bool
        Write the corner and recovery plots.
    progress : bool, optional
        Progress bars (default ``cfg.sampler.progress``).
    design : DesignProduct, optional
        The design of a station beam for the mock data (default: :func:`station_design`,
        which reads it and refuses to run it).
    problem : Problem, optional
        The problem to fit, built in Python (:meth:`Problem.from_objects`, a plug-in's
        model, ...); its data are the data (so ``data``, ``data_path`` and ``design`` must
        not be given). The run folder records the problem's fingerprint
        (:meth:`Problem.fingerprint`) and refuses to resume another problem's runs.

    Returns
    -------
    dict of str -> Result
        One entry per sampler (empty on MPI worker ranks).
    """
    from eorinfer.samplers.pool import MPIPool, make_pool

    if cfg is None:
        from eorinfer.pipeline.defaults import default_config

        cfg = default_config()
    if problem is not None and not (data is None and data_path is None and design is None):
        raise ConfigError("problem", "given with data, data_path or design",
                          "a Problem alone (it holds its data) or the data without one")
    names = _sampler_names(sampler)
    out = Path(outdir) if outdir is not None else default_outdir(cfg.name, "fit")
    if problem is None and data is None and data_path is None and not cfg.data.file:
        check_sampling(cfg, warn=False)  # before the design below: fail in seconds
        if design is None and _station_design_path(cfg, out / "design") is not None:
            if not force:  # refuse another configuration's folder first
                check_same_config(cfg, out)
            design = station_design(cfg, out / "design")
    pool = make_pool(cfg.sampler.pool)
    if isinstance(pool, MPIPool) and not pool.is_master():
        pool.wait()
        return {}
    try:
        return _fit(cfg, names, out, resume, force, data, data_path, plots,
                    cfg.sampler.progress if progress is None else progress, pool, design,
                    problem)
    finally:
        if pool is not None:
            pool.close()


def station_design(cfg: AnalysisConfig, design_dir: Path) -> DesignProduct | None:
    """The design product a ``beam.kind = "station"`` configuration's mock data need.

    Simulating the data through a station beam needs the antenna weights. When
    ``design.file`` names a design.nc, that is read; else a ``design_dir / "design.nc"``
    already there is read and checked against the configuration. The design is never run
    here: a configuration without either is refused in one line that says how to make one
    (``eorinfer design``, or ``eorinfer run``, which designs, prunes, simulates and fits).
    The product travels typed to the data (:func:`fit`), not as a path in the configuration.

    Parameters
    ----------
    cfg : AnalysisConfig
    design_dir : path
        Folder of the design product (e.g. ``<fit folder>/design``).

    Returns
    -------
    DesignProduct or None
        None for a configuration that needs no design.

    Raises
    ------
    ConfigError
        ``design.file``: a station beam and no design product.
    """
    from eorinfer.pipeline.assemble_design import check_design_matches
    from eorinfer.products.design import read_design

    path = _station_design_path(cfg, design_dir)
    if path is None:
        return None
    if cfg.design.file:
        return read_design(path)  # as given (its channels must cover the data's)
    if not path.is_file():
        raise ConfigError("design.file", "", "a design product for the station beam of the "
                          "mock data (fit never runs the design): make one with `eorinfer "
                          "design CONFIG --out DIR` and add --set design.file=DIR/design.nc, "
                          "or run `eorinfer run CONFIG` (design, prune, simulate and fit)")
    product = read_design(path)
    check_design_matches(product, cfg)
    return product


def _design_record(design: DesignProduct | None) -> dict[str, Any]:
    """Which design the mock data's beam and noise came from, for ``config_complete.toml``.

    The design travels as an object (``eorinfer run`` passes its pruned design), so the
    configuration may name no file: the digest of its weights, positions, kept antennas and
    noise factors identifies it.
    """
    if design is None:
        return {}
    from eorinfer.utils.provenance import array_digest

    return {"design_digest": array_digest(design.freq_mhz, design.weights, design.x_m,
                                          design.y_m, design.kept, design.noise_factor)}


def _station_design_path(cfg: AnalysisConfig, design_dir: Path) -> Path | None:
    """The design.nc :func:`station_design` uses (None when none is needed)."""
    if cfg.beam.kind != "station":
        return None
    return Path(cfg.design.file) if cfg.design.file else Path(design_dir) / "design.nc"


def _load_data(cfg: AnalysisConfig, out: Path, resume: bool, data: ObservedSpectrum | None,
               data_path: str | os.PathLike[str] | None,
               design: DesignProduct | None = None) -> ObservedSpectrum:
    if data is not None:
        return data
    if data_path is not None or cfg.data.file:
        from eorinfer.pipeline.measured_data import load_measured

        return load_measured(cfg, data_path, log=progress_log())
    if resume and (out / "observed.nc").is_file():
        return read_spectrum_data(out / "observed.nc", cfg, design=design)
    return mock_data(cfg, design=design)


def _problem_record(problem: Problem) -> tuple[dict[str, Any], str]:
    """``config_complete.toml``'s record of a Python-built problem, and its digest."""
    import hashlib
    import json

    fp = problem.fingerprint()
    digest = hashlib.sha256(json.dumps(fp, sort_keys=True, default=str).encode()).hexdigest()
    return {"problem": {"source": "Problem", "digest": digest[:16], **fp}}, digest[:16]


def _check_problem_sampling(cfg: AnalysisConfig, names: tuple[str, ...],
                            problem: Problem) -> None:
    """:func:`check_sampling`'s sampler sizes on a Python-built problem's free parameters."""
    from eorinfer.config.inference import check_dynesty_runs

    ndim = len(problem.param_names)
    walkers = cfg.sampler.emcee.walkers
    if "emcee" in names and walkers < 2 * ndim:
        raise ConfigError("sampler.emcee.walkers", walkers,
                          f"at least 2 x ndim = {2 * ndim} walkers for the {ndim} free "
                          f"parameters ({', '.join(problem.param_names)})")
    if "dynesty" in names:
        dyn = cfg.sampler.dynesty
        check_dynesty_runs(dyn.nlive, dyn.runs, dyn.dynamic, ndim)


def _fit(cfg: AnalysisConfig, names: tuple[str, ...], out: Path, resume: bool, force: bool,
         data: ObservedSpectrum | None, data_path: Any, plots: bool, progress: bool,
         pool: Any, design: DesignProduct | None = None,
         given: Problem | None = None) -> dict[str, Result]:
    from eorinfer.config import config_to_dict
    from eorinfer.products.result_io import read_result, write_result

    out.mkdir(parents=True, exist_ok=True)
    extra, digest = _problem_record(given) if given is not None else ({}, None)
    prepare_fit_folder(cfg, out, names, resume=resume, force=force, problem_digest=digest)
    obs = given.data if given is not None else _load_data(cfg, out, resume, data, data_path,
                                                          design)
    if given is None:
        check_sampling(cfg, n_channels=int(np.size(obs.freq_mhz)), warn=False)
    else:
        _check_problem_sampling(cfg, names, given)
    problem = given if given is not None else build_problem(cfg, obs)
    if given is None and _lst_bins(problem) > 1:  # per-bin coefficients may be sampled
        _check_problem_sampling(cfg, names, problem)
    chash = config_hash({**config_to_dict(cfg), **extra})
    write_config_complete(cfg, out, extra={"command": "fit",
                                           "resolved_priors": problem.resolved_priors,
                                           "marginalised": problem.marginalised,
                                           "data_source": str(obs.meta.get("source", "")),
                                           **_design_record(design), **extra})
    write_observed_spectrum(obs, out / "observed.nc")
    def run_one(name: str) -> Result:
        target = out / f"{result_stem(name)}.nc"
        if resume and target.is_file():
            return read_result(target)
        seed = int(cfg.sampler.seed) + _seed_offset(name)
        res = run_checked(from_config(name, cfg.sampler), problem.likelihood, problem.priors, name,
                          seed=seed, outdir=out, resume=resume, pool=pool,
                          progress=progress, config_hash=chash)
        res = _with_meta(res, problem)
        write_result(res, target)
        return res

    def run_referee() -> Result | None:
        return _referee(cfg, problem, out, chash, resume) if cfg.sampler.referee.run else None

    beside = concurrent_plan(cfg, names, pool)
    referee: Result | None = None
    if beside:
        results, referee = _run_beside_emcee(run_one, run_referee, out, cfg.sampler.referee.run)
    else:
        results = {result_stem(name): run_one(name) for name in names}
    comp = write_tables(results, obs, out)
    remedy = None
    if comp and comp["agreement"]["verdict"] == "fail" and cfg.sampler.remedy == "rerun":
        remedy = _rerun_worse(cfg, results, comp["agreement"], problem, out, chash, pool,
                              progress)
        comp = write_tables(results, obs, out)
    if not beside:
        referee = run_referee()
    write_verdicts(results, comp.get("agreement") if comp else None, referee, out, remedy)
    if getattr(problem.likelihood, "profile", False):  # maxsmooth: is data - signal smooth?
        from eorinfer.foreground.maxsmooth import write_smoothness_verdict
        write_smoothness_verdict(results, problem.likelihood, out, problem.priors)
    if plots:
        _write_plots(results, problem, out)
    return results


def _lst_bins(problem: Problem) -> int:
    """K of an LST-resolved joint problem (0 for a 24 h fit)."""
    return int(getattr(problem.likelihood, "n_bins", 0) or 0)


def _write_plots(results: dict[str, Result], problem: Problem, out: Path) -> None:
    """The corner and recovery plots; an LST-resolved fit's recovery shows LST bin 0.

    The recovery figure of a joint fit (K bins) is drawn on bin 0's spectrum with the joint
    21 cm posterior (each bin's foreground-subtracted spectrum estimates the same signal).
    With sampled per-bin coefficients (``marginalise_foreground = false``, K > 1) only the
    corner plots are written: the recovery figure takes one bin's parameter vector.
    """
    from eorinfer.report.inference_plots import plot_corner, write_fit_plots

    k = _lst_bins(problem)
    if k == 0:
        write_fit_plots(results, problem, out)
        return
    if k > 1 and not problem.marginalised:
        truth = problem.data.truth or {}
        for name, res in results.items():
            plot_corner(res, out / f"corner_{name}.png", truth)
        return
    import dataclasses

    view = dataclasses.replace(problem, likelihood=problem.likelihood.bins[0],
                               data=problem.data.bin(0))  # type: ignore[attr-defined]
    write_fit_plots(results, view, out)


def concurrent_plan(cfg: AnalysisConfig, names: tuple[str, ...], pool: Any) -> bool:
    """True when dynesty and the referee run in a second process beside emcee.

    That needs ``sampler.concurrent``, both samplers, no likelihood pool (a pool already
    spreads the work) and at least two usable cores (:func:`~eorinfer.pipeline.beside.
    usable_cores`); otherwise everything runs one after another in this process.
    """
    from eorinfer.pipeline.beside import usable_cores

    return (bool(cfg.sampler.concurrent) and set(names) == set(SAMPLERS) and pool is None
            and usable_cores() >= 2)


def _run_beside_emcee(run_one: Any, run_referee: Any, out: Path,
                      with_referee: bool) -> tuple[dict[str, Result], Result | None]:
    """emcee here, dynesty then the referee in a forked child; both results read back.

    The child writes ``dynesty.nc`` (and ``referee.nc``) as the serial path does; every
    sampler has its own seed, so the results are the serial path's. An interrupt stops the
    child too (it checkpoints dynesty on SIGTERM).
    """
    from eorinfer.pipeline.beside import start_beside
    from eorinfer.products.result_io import read_result

    def side() -> None:
        run_one("dynesty")
        run_referee()

    child = start_beside(side, "dynesty and the referee" if with_referee else "dynesty")
    try:
        emcee_res = run_one("emcee")
        child.wait()
    except BaseException as exc:
        child.stop(exc)
        raise
    referee = read_result(out / "referee.nc") if with_referee else None
    return {"emcee": emcee_res, "dynesty": read_result(out / "dynesty.nc")}, referee


def _rerun_worse(cfg: AnalysisConfig, results: dict[str, Result], agree: dict[str, Any],
                 problem: Problem, out: Path, chash: str, pool: Any,
                 progress: bool) -> dict[str, Any]:
    """The documented remedy: rerun the sampler with the worse diagnostics once, stronger."""
    import dataclasses

    from eorinfer.products.result_io import write_result

    worse = "dynesty" if agree.get("better") == "emcee" else "emcee"
    sc = cfg.sampler
    if worse == "dynesty":
        stronger = {"dynesty": {"nlive": 2 * sc.dynesty.nlive, "sample": "rslice"}}
        change = (f"nlive {sc.dynesty.nlive} -> {2 * sc.dynesty.nlive}, sample "
                  f"{sc.dynesty.sample} -> rslice")
    else:
        stronger = {"emcee": {"steps": 2 * sc.emcee.steps, "moves": "de"}}
        change = f"steps {sc.emcee.steps} -> {2 * sc.emcee.steps}, moves {sc.emcee.moves} -> de"
    write_result(results[worse], out / f"{worse}_first.nc")
    (out / CHECKPOINTS[worse]).unlink(missing_ok=True)
    seed = int(cfg.sampler.seed) + SAMPLERS.index(worse) + 100
    res = from_config(worse, cfg.sampler, stronger).run(
        problem.likelihood, problem.priors, seed=seed, outdir=out, pool=pool,
        progress=progress, config_hash=chash)
    res = _with_meta(res, problem)
    meta = dict(res.meta)
    meta["remedy"] = change
    res = dataclasses.replace(res, meta=meta)
    write_result(res, out / f"{worse}.nc")
    results[worse] = res
    return {"rerun": worse, "change": change, "first_run": f"{worse}_first.nc",
            "first_agreement": agree["verdict"]}


def _referee(cfg: AnalysisConfig, problem: Problem, out: Path, chash: str, resume: bool) -> Result:
    """Run (or, when resuming, read) the independent referee and write ``referee.nc``."""
    from eorinfer.products.result_io import read_result, write_result

    target = out / "referee.nc"
    if resume and target.is_file():
        return read_result(target)
    ref = from_config("referee", cfg.sampler).run(
        problem.likelihood, problem.priors, seed=int(cfg.sampler.seed) + 7, config_hash=chash)
    ref = _with_meta(ref, problem)
    write_result(ref, target)
    return ref


def verdicts(results: dict[str, Result], agree: dict[str, Any] | None,
             referee: Result | None = None, remedy: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    """Every verdict of a fit in one JSON-ready dict.

    Returns
    -------
    dict
        ``samplers``: name -> ``{"converged", "convergence"}``; ``converged`` (all runs);
        ``agreement`` (None for one sampler); ``referee`` (None unless run): its ln Z,
        Pareto k, moments, and per sampler the agreement with it, tail masses beyond its 5 %
        / 95 % quantiles and ln Z; ``remedy`` (what was rerun, if anything); ``lines``: the
        plain-text verdict lines (report, console).
    """
    from eorinfer.results import agreement as agreement_mod
    from eorinfer.results.convergence import one_line, verdict_of, with_precision
    from eorinfer.samplers.referee import tail_masses

    out: dict[str, Any] = {"samplers": {}, "agreement": agree, "referee": None,
                           "remedy": remedy}
    lines = []
    for name, res in results.items():
        v = with_precision(verdict_of(res.meta))
        out["samplers"][name] = {"converged": bool(v["converged"]), "convergence": v}
        lines.append(one_line(name, v))
    out["converged"] = all(e["converged"] for e in out["samplers"].values())
    if agree is not None:
        lines.append(agreement_mod.one_line(agree))
    if remedy is not None:
        lines.append(f"remedy: {remedy['rerun']} rerun ({remedy['change']}); verdicts above "
                     "are after the rerun")
    if referee is not None:
        rv = with_precision(verdict_of(referee.meta))
        entry: dict[str, Any] = {
            "logz": float(referee.logz), "logzerr": float(referee.logzerr),
            "pareto_k": referee.meta.get("pareto_k"), "kish_ess": referee.meta.get("kish_ess"),
            "wall_s": referee.meta.get("wall_s"), "n_calls": referee.meta.get("n_calls"),
            "converged": bool(rv["converged"]), "convergence": rv,
            "mean": dict(zip(referee.param_names, referee.mean().tolist(), strict=True)),
            "sd": dict(zip(referee.param_names, referee.std().tolist(), strict=True)),
            "samplers": {}}
        lines.append(one_line("referee", rv) + f" (Pareto k = {entry['pareto_k']:.2f})")
        for name, res in results.items():
            a = agreement_mod.compare_pair(res, referee)
            entry["samplers"][name] = {"agreement": a, "tail_masses": tail_masses(res, referee),
                                       "logz": float(res.logz), "logzerr": float(res.logzerr)}
            lines.append(agreement_mod.one_line(a))
        out["referee"] = entry
    out["lines"] = lines
    return out


def write_verdicts(results: dict[str, Result], agree: dict[str, Any] | None,
                   referee: Result | None, out: Path,
                   remedy: dict[str, Any] | None = None) -> Path:
    """Write :func:`verdicts` to ``verdicts.json`` atomically."""
    import json

    from eorinfer.utils.io import atomic_write_text

    body = verdicts(results, agree, referee, remedy)
    text = json.dumps(body, indent=1, default=float).replace("NaN", "null")
    return atomic_write_text(out / "verdicts.json", text.replace("Infinity", "null") + "\n")


def _with_meta(res: Result, problem: Problem) -> Result:
    import dataclasses

    meta = dict(res.meta)
    meta["marginalised_foreground"] = problem.marginalised
    meta["resolved_priors"] = problem.resolved_priors
    if _lst_bins(problem):  # an LST-resolved joint fit: K and the bin centres (h)
        meta["lst_bins"] = _lst_bins(problem)
        meta["lst_hours"] = [float(h) for h in problem.data.lst_hours]  # type: ignore[attr-defined]
    check = getattr(problem.likelihood, "importance_check", None)
    if check:
        meta["importance_check"] = dict(check)
    return dataclasses.replace(res, meta=meta)


def write_tables(results: dict[str, Result], obs: ObservedSpectrum, out: Path) -> dict[str, Any]:
    """``summary.csv`` and, for two samplers, the comparison files; returns the comparison."""
    from eorinfer.results.compare import compare_results, write_comparison
    from eorinfer.results.diagnostics import summarise, write_summary_csv

    comp: dict[str, Any] = {}
    if len(results) == 2:
        comp = compare_results(results["emcee"], results["dynesty"])
        write_comparison(comp, out)
    rows = summarise(list(results.values()), obs.truth,
                     agreement=comp.get("agreement") if comp else None)
    write_summary_csv(rows, out / "summary.csv")
    return comp
