"""Model comparison: Bayes factors from dynesty evidences over several seeds, with BIC/AIC.

The grid (``[compare]`` of the configuration) is two scans around the configured model, on
one mock data set (the configured sky, signal and noise realisation):

- the 21 cm model: each of ``compare.signal_models`` (e.g. none, tanh, gaussian, physical) at
  the configured foreground degree;
- the foreground degree: each of ``compare.degrees`` with the configured 21 cm model.

Every model is run with dynesty once per seed of ``compare.seeds``; the scatter of ln Z over
seeds is the sampler's run-to-run error, shown next to dynesty's own ``logzerr``. ln Bayes
factors are quoted against a reference row (the configured model). BIC = k ln n - 2 ln L_max
and AIC = 2 k - 2 ln L_max use the maximum of the full likelihood (foreground coefficients
included, k counts them) found by polishing the best dynesty sample.

Jeffreys' scale for |ln B|: < 1 inconclusive, 1-2.5 weak, 2.5-5 moderate, > 5 strong
("decisive" in the sense used in the report).

How trustworthy each ln B is:

- **error**: the error of a model's seed-mean ln Z is the larger of two estimates of the same
  run-to-run error, the seed scatter s / sqrt(n) and dynesty's own sqrt(mean(logzerr^2) / n)
  (n seeds); ln B's error adds the two models' in quadrature. Fewer than 3 seeds is flagged
  (``few_seeds``): a scatter of 2 runs says little.
- **prior sensitivity**: every model is rerun (first seed) with the foreground prior width
  multiplied by each of ``compare.width_factors`` (default 1/10 and 10), and ln B is reported
  at each width; a verdict that flips across widths, or an ln B that moves by more than
  1 nat, is flagged (``prior_sensitive``).
- **a width-independent choice of the degree**: the 21 cm posterior (mean and sd of every
  signal parameter, from the first seed's run) at each degree of the degree scan; the
  ``posterior_stable_degree`` is the lowest degree whose 21 cm posterior means lie within
  one posterior sd of those at every higher degree scanned. It does not depend on the prior
  width (the posteriors are data-dominated) and is reported next to ln B.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.errors import ConfigError
from eorinfer.pipeline.compare_io import write_outputs
from eorinfer.utils.deprecation import moved_names
from eorinfer.utils.registry import signals

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.inference.build import Problem
    from eorinfer.inference.data import ObservedSpectrum

__getattr__ = moved_names(__name__, {"max_full_loglike": "eorinfer.inference.fitter",
                                     "write_compare": "eorinfer.pipeline.compare_io"})


@dataclass(frozen=True)
class ModelSpec:
    """One model of the comparison grid.

    Attributes
    ----------
    label : str
        e.g. ``"tanh, degree 7"``.
    signal_model : str
    degree : int
        Foreground polynomial degree.
    scan : str
        ``"signal"``, ``"degree"`` or ``"foreground"`` (which scan the row belongs to; the
        reference model belongs to all).
    foreground : str
        Foreground family ("" = the configured one).
    """

    label: str
    signal_model: str
    degree: int
    scan: str = ""
    foreground: str = ""


@dataclass(frozen=True)
class EvidenceRun:
    """One dynesty run of one model with one seed.

    Attributes
    ----------
    label : str
    seed : int
    logz, logzerr : float
        ln evidence and dynesty's error estimate.
    max_logl : float
        Maximum of the full likelihood.
    n_params : int
        Free parameters k (signal + foreground coefficients).
    n_data : int
        Number of channels n.
    wall_s : float
    rms_mk : float
        rms of T_obs minus the maximum-likelihood model, mK.
    width_factor : float
        Foreground prior width relative to the configured one.
    signal_mean, signal_sd : dict, optional
        Posterior mean and sd of each sampled 21 cm parameter.
    """

    label: str
    seed: int
    logz: float
    logzerr: float
    max_logl: float
    n_params: int
    n_data: int
    wall_s: float = 0.0
    rms_mk: float = float("nan")
    width_factor: float = 1.0
    signal_mean: dict[str, float] | None = None
    signal_sd: dict[str, float] | None = None


def information_criteria(max_logl: float, k: int, n: int) -> tuple[float, float]:
    """(BIC, AIC) from the maximum log likelihood, k parameters and n data points."""
    return k * np.log(n) - 2.0 * max_logl, 2.0 * k - 2.0 * max_logl


def jeffreys(ln_b: float) -> str:
    """Verbal strength of a ln Bayes factor on Jeffreys' scale (sign: which model is favoured)."""
    a = abs(ln_b)
    word = ("inconclusive" if a < 1 else "weak" if a < 2.5 else "moderate" if a < 5
            else "strong")
    return word if a < 1 else f"{word} ({'for' if ln_b > 0 else 'against'})"


def grid_specs(signal_model: str, degree: int, signal_models: Sequence[str],
               degrees: Sequence[int]) -> list[ModelSpec]:
    """The two scans around the reference model (signal model, degree), without duplicates."""
    specs = [ModelSpec(f"{signal_model}, degree {degree}", signal_model, int(degree), "reference")]
    for m in signal_models:
        if m != signal_model:
            specs.append(ModelSpec(f"{m}, degree {degree}", m, int(degree), "signal"))
    for d in degrees:
        if int(d) != int(degree):
            specs.append(ModelSpec(f"{signal_model}, degree {d}", signal_model, int(d), "degree"))
    return specs


def compare_table(runs: Sequence[EvidenceRun], specs: Sequence[ModelSpec],
                  reference: str) -> list[dict[str, Any]]:
    """Aggregate runs over seeds: ln Z, its scatter, ln B against ``reference``, BIC, AIC.

    Parameters
    ----------
    runs : sequence of EvidenceRun
    specs : sequence of ModelSpec
    reference : str
        Label of the reference model.

    Returns
    -------
    list of dict
        One row per model, in the order of ``specs``.
    """
    by: dict[str, list[EvidenceRun]] = {}
    for r in runs:
        if r.width_factor == 1.0:
            by.setdefault(r.label, []).append(r)
    if reference not in by:
        raise ConfigError("compare.reference", reference, f"one of {sorted(by)}")
    ref = by[reference]
    ref_z, ref_err = _mean_and_error(ref)
    ref_bic = information_criteria(max(r.max_logl for r in ref), ref[0].n_params, ref[0].n_data)
    by_width = {}
    for r in runs:
        if r.width_factor != 1.0:
            by_width.setdefault((r.label, r.width_factor), []).append(r.logz)
    factors = sorted({r.width_factor for r in runs if r.width_factor != 1.0})
    stable = stable_degree(runs, specs)
    rows = []
    for spec in specs:
        rs = by.get(spec.label)
        if not rs:
            continue
        z = np.array([r.logz for r in rs])
        zerr = np.array([r.logzerr for r in rs])
        max_logl = max(r.max_logl for r in rs)
        bic, aic = information_criteria(max_logl, rs[0].n_params, rs[0].n_data)
        scatter = float(z.std(ddof=1)) if z.size > 1 else float("nan")
        mean_z, err_z = _mean_and_error(rs)
        ln_b = float(mean_z - ref_z)
        err_b = 0.0 if spec.label == reference else float(np.hypot(err_z, ref_err))
        row = {"model": spec.label, "signal_model": spec.signal_model,
               "degree": spec.degree, "scan": spec.scan, "n_seeds": int(z.size),
               "logz_mean": float(z.mean()), "logz_scatter": scatter,
               "logzerr_mean": float(zerr.mean()),
               "ln_bayes_vs_reference": ln_b, "ln_bayes_err": err_b,
               "verdict": "reference" if spec.label == reference else jeffreys(ln_b),
               "few_seeds": bool(z.size < 3 or len(ref) < 3),
               "max_logl": float(max_logl), "k": rs[0].n_params, "BIC": float(bic),
               "AIC": float(aic), "dBIC_vs_reference": float(bic - ref_bic[0]),
               "dAIC_vs_reference": float(aic - ref_bic[1]),
               "wall_s": float(sum(r.wall_s for r in runs if r.label == spec.label)),
               "residual_rms_mk": float(min(r.rms_mk for r in rs))}
        sensitive = False
        for f in factors:
            zf, rf = by_width.get((spec.label, f)), by_width.get((reference, f))
            val = float(np.mean(zf) - np.mean(rf)) if zf and rf else float("nan")
            row[f"ln_bayes_width_x{f:g}"] = val
            if spec.label != reference and np.isfinite(val):
                sensitive |= jeffreys(val) != jeffreys(ln_b) or abs(val - ln_b) > 1.0
        row["prior_sensitive"] = bool(sensitive)
        row["posterior_shift_vs_higher_degrees"] = stable["shifts"].get(spec.degree) \
            if spec.signal_model == specs[0].signal_model else None
        row["posterior_stable_degree"] = stable["degree"]
        rows.append(row)
    return rows


def _mean_and_error(rs: Sequence[EvidenceRun]) -> tuple[np.ndarray, float]:
    """Seed-mean ln Z and its error: max(scatter / sqrt(n), sqrt(mean(logzerr^2) / n))."""
    z = np.array([r.logz for r in rs], float)
    zerr = np.array([r.logzerr for r in rs], float)
    n = z.size
    scatter = float(z.std(ddof=1)) / np.sqrt(n) if n > 1 else 0.0
    own = float(np.sqrt(np.mean(zerr**2) / n))
    return np.asarray(z.mean()), float(max(scatter, own))


def stable_degree(runs: Sequence[EvidenceRun], specs: Sequence[ModelSpec]) -> dict[str, Any]:
    """The width-independent degree choice: stability of the 21 cm posterior across degrees.

    Parameters
    ----------
    runs : sequence of EvidenceRun
        Those of the reference signal model at width factor 1 with ``signal_mean`` /
        ``signal_sd`` are used (first seed of each degree).
    specs : sequence of ModelSpec
        ``specs[0]`` is the reference (its signal model defines the degree scan).

    Returns
    -------
    dict
        ``degree`` (lowest degree whose posterior means are within 1 sd of every higher
        degree's; None if undetermined), ``shifts`` (degree -> largest |d mean| / sd against
        the higher degrees, over the signal parameters).
    """
    model = specs[0].signal_model
    first: dict[int, EvidenceRun] = {}
    for spec in specs:
        if spec.signal_model != model:
            continue
        for r in runs:
            if r.label == spec.label and r.width_factor == 1.0 and r.signal_mean:
                first.setdefault(spec.degree, r)
    degrees = sorted(first)
    shifts: dict[int, float] = {}
    for i, d in enumerate(degrees):
        worst = 0.0
        for d2 in degrees[i + 1:]:
            a, b = first[d], first[d2]
            for name, m in (a.signal_mean or {}).items():
                sd = (b.signal_sd or {}).get(name, float("nan"))
                if name in (b.signal_mean or {}) and sd > 0:
                    worst = max(worst, abs(m - b.signal_mean[name]) / sd)
        shifts[d] = float(worst) if i + 1 < len(degrees) else float("nan")
    stable = None
    for i, d in enumerate(degrees[:-1]):
        if all(shifts[d2] < 1.0 for d2 in degrees[i:-1]):
            stable = d
            break
    return {"degree": stable, "shifts": shifts}


def run_grid(specs: Sequence[ModelSpec], seeds: Sequence[int],
             fit_one: Callable[[ModelSpec, int], EvidenceRun],
             progress: Callable[[str], None] | None = None) -> list[EvidenceRun]:
    """Run ``fit_one(spec, seed)`` for every model and seed."""
    runs = []
    total = len(specs) * len(seeds)
    for spec in specs:
        for seed in seeds:
            r = fit_one(spec, int(seed))
            runs.append(r)
            if progress is not None:
                progress(f"  [{len(runs)}/{total}] {spec.label}, seed {seed}: ln Z = "
                         f"{r.logz:.2f} +- {r.logzerr:.2f} ({r.wall_s:.1f} s)")
    return runs


# --------------------------------------------------------------------------- from a config


def spec_config(cfg: AnalysisConfig, spec: ModelSpec) -> AnalysisConfig:
    """The configuration of one model of the grid (signal model, degree and their priors)."""
    import dataclasses

    if spec.signal_model == cfg.signal.model:
        sig_priors = {k: v for k, v in cfg.priors.items()
                      if k != "foreground" and not _is_coeff(k)
                      and k not in ("sigma0_k", "sigma_index")}
        signal = cfg.signal
    else:
        sig_priors = dict(cfg.compare.priors.get(spec.signal_model, {}))
        signal = dataclasses.replace(cfg.signal, model=spec.signal_model, params={})
        if (spec.signal_model != "none" and not sig_priors  # a plug-in: priors from bounds
                and signals.is_builtin(spec.signal_model)):
            raise ConfigError(f"compare.priors.{spec.signal_model}", None,
                              f"a table of priors for the parameters of the "
                              f"{spec.signal_model!r} model (see docs/pipeline.md)")
    fg_priors = {k: v for k, v in cfg.priors.items()
                 if k == "foreground" or (_is_coeff(k) and int(k[1:]) <= spec.degree)}
    # fitted-noise priors are shared by every model (they must not differ between rows)
    fg_priors.update({k: v for k, v in cfg.priors.items() if k in ("sigma0_k", "sigma_index")})
    fg = dataclasses.replace(cfg.foreground, degree=spec.degree)
    if spec.foreground:
        fg = dataclasses.replace(fg, model=spec.foreground)
    return dataclasses.replace(cfg, signal=signal, foreground=fg,
                               priors={**sig_priors, **fg_priors})


def widen_foreground_prior(cfg: AnalysisConfig, factor: float) -> AnalysisConfig:
    """``cfg`` with the ``[priors.foreground]`` width (and explicit normal a_i sds) x factor."""
    import dataclasses

    if factor == 1.0:
        return cfg
    from eorinfer.config.inference import PriorSpec

    priors = dict(cfg.priors)
    group = priors.get("foreground")
    if group is None:
        group = PriorSpec(dist="smooth_foreground", width=1.0)
    base = 1.0 if group.width is None else group.width
    priors["foreground"] = dataclasses.replace(group, width=base * factor)
    for k, v in cfg.priors.items():
        if _is_coeff(k) and v.dist == "normal" and v.sd is not None:
            priors[k] = dataclasses.replace(v, sd=v.sd * factor)
    return dataclasses.replace(cfg, priors=priors)


def _is_coeff(name: str) -> bool:
    return len(name) > 1 and name[0] == "a" and name[1:].isdigit()


def comparison_specs(cfg: AnalysisConfig) -> list[ModelSpec]:
    """Every model of the comparison (the scans and the foreground families), reference first.

    Each model's configuration is built once here, so that an invalid one stops the
    comparison before anything runs.
    """
    from eorinfer.pipeline.compare_data import foreground_specs

    specs = grid_specs(cfg.signal.model, cfg.foreground.degree, cfg.compare.signal_models,
                       cfg.compare.degrees)
    specs += foreground_specs(cfg)
    for s in specs:
        spec_config(cfg, s)
    return specs


def compare_from_config(cfg: AnalysisConfig, outdir: str | os.PathLike[str] | None = None,
                        *, data: ObservedSpectrum | None = None,
                        progress: bool = True) -> dict[str, Any]:
    """Run the comparison grid of ``cfg.compare`` with dynesty and write the tables.

    Parameters
    ----------
    cfg : AnalysisConfig
    outdir : path, optional
        Default ``chains/<name>/compare``.
    data : ObservedSpectrum, optional
        The spectrum (default: the measured spectrum of ``[data]`` when ``data.file`` is set,
        else ``data.nc`` of the run folder ``chains/<name>`` if it exists, else
        :func:`eorinfer.inference.data.mock_data` of ``cfg``).
    progress : bool
        One log line per dynesty run on stderr.

    Returns
    -------
    dict
        ``outdir``, ``rows``, ``files``.
    """
    import time

    from eorinfer.inference.build import build_problem
    from eorinfer.pipeline.compare_data import comparison_data
    from eorinfer.samplers import from_config, sampler_settings
    from eorinfer.utils.console import progress_log

    out = Path(outdir) if outdir is not None else Path("chains") / cfg.name / "compare"
    data = comparison_data(cfg, out) if data is None else data
    specs = comparison_specs(cfg)
    dyn = sampler_settings(cfg, cfg.compare.sampler, section="compare.sampler").dynesty
    nlive, dlogz = dyn.nlive, dyn.dlogz
    sampler = from_config("dynesty", cfg, cfg.compare.sampler, section="compare.sampler")
    problems: dict[tuple[str, float], Any] = {}

    def fit_one(spec: ModelSpec, seed: int, factor: float = 1.0) -> EvidenceRun:
        key = (spec.label, factor)
        if key not in problems:
            scfg = widen_foreground_prior(spec_config(cfg, spec), factor)
            problems[key] = (scfg, build_problem(scfg, data))
        scfg, problem = problems[key]
        n_fg = len(problem.sky_model.foreground.param_names)
        k = problem.priors.ndim + (n_fg if problem.marginalised else 0)
        t0 = time.perf_counter()
        if problem.priors.ndim == 0:  # nothing to sample: the marginal likelihood is Z
            logz = float(problem.likelihood.log_likelihood(problem.priors.full(np.zeros(0))))
            logzerr, best = 0.0, np.zeros(0)
            moments: tuple[dict[str, float], dict[str, float]] = ({}, {})
        else:
            res = sampler.run(problem.likelihood, problem.priors, seed=seed)
            logz, logzerr = float(res.logz), float(res.logzerr)
            best = np.asarray(res.samples)[int(np.argmax(res.log_likelihood))]
            moments = (dict(zip(res.param_names, res.mean().tolist(), strict=True)),
                       dict(zip(res.param_names, res.std().tolist(), strict=True)))
        # the information criteria and the rms at the configured prior only
        max_logl, rms = _best_fit(scfg, data, problem, best) if factor == 1.0 else (
            float("nan"), float("nan"))
        return EvidenceRun(spec.label, seed, logz, logzerr, max_logl, int(k),
                           int(np.size(data.freq_mhz)), time.perf_counter() - t0, rms_mk=rms,
                           width_factor=float(factor),
                           signal_mean=moments[0] if problem.priors.ndim else None,
                           signal_sd=moments[1] if problem.priors.ndim else None)

    log = progress_log(progress)
    runs = run_grid(specs, cfg.compare.seeds, fit_one, log)
    for f in cfg.compare.width_factors:
        if float(f) != 1.0:
            runs += run_grid(specs, cfg.compare.seeds[:1],
                             lambda spec, seed, f=float(f): fit_one(spec, seed, f), log)
    rows = compare_table(runs, specs, specs[0].label)
    return write_outputs(cfg, data, out, rows, runs, {"nlive": nlive, "dlogz": dlogz},
                          progress)


def _best_fit(cfg: AnalysisConfig, data: ObservedSpectrum, problem: Problem,
              best: np.ndarray) -> tuple[float, float]:
    """Maximum of the full likelihood near ``best`` and the rms (mK) of its residual."""
    from eorinfer.inference.fitter import max_full_loglike

    max_logl, theta = max_full_loglike(cfg, data, problem, best, return_theta=True)
    n_sky = len(problem.sky_model.param_names)
    rms = 1e3 * float(np.sqrt(np.mean((data.t_k - problem.sky_model(theta[:n_sky])) ** 2)))
    return max_logl, rms
