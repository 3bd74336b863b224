"""Model comparison: Bayes factors from dynesty evidences over several seeds, with BIC/AIC.

The grid (``[compare]`` of the configuration) is two scans around the configured model, on
one mock data set (the configured sky, signal and noise realisation):

- the 21 cm model: each of ``compare.signal_models`` (e.g. none, tanh, gaussian, physical) at
  the configured foreground degree;
- the foreground degree: each of ``compare.degrees`` with the configured 21 cm model;
- the number N of index regions of the ``"regions"`` foreground: each of ``compare.regions``
  with the configured 21 cm model (:func:`~eorinfer.pipeline.compare_stats.regions_scan`
  names the evidence-preferred N; these rows are not rerun at other prior widths, their
  prior sensitivity is "not checked"). A configured regions family has no degree scan.

Every model is run with dynesty (or the nested plug-in ``sampler.name`` names, e.g.
``ultranest``: :func:`evidence_sampler`) once per seed of ``compare.seeds``; the scatter of
ln Z over seeds is the sampler's run-to-run error, shown next to dynesty's own ``logzerr``. ln Bayes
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
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.errors import ConfigError
from eorinfer.pipeline.compare_data import (
    comparison_data,
    foreground_specs,
    regions_label,
    regions_specs,
)
from eorinfer.pipeline.compare_io import write_bands, write_outputs
from eorinfer.pipeline.compare_stats import (
    EvidenceRun,
    ModelSpec,
    compare_table,
    grid_specs,
    information_criteria,
    jeffreys,
    regions_scan,
    stable_degree,
)
from eorinfer.utils.registry import samplers, signals

__all__ = [
    "EvidenceRun", "ModelSpec", "band_scan", "compare_from_config", "compare_table",
    "comparison_sampler", "comparison_specs", "evidence_sampler", "grid_specs",
    "information_criteria", "jeffreys", "regions_scan", "run_grid", "spec_config",
    "stable_degree", "widen_foreground_prior",
]

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.inference.build import Problem
    from eorinfer.products.observed import ObservedSpectrum
    from eorinfer.samplers.base import Sampler
    from eorinfer.samplers.referee import ImportanceReferee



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
    """The configuration of one model of the grid (signal model, degree and their priors).

    A row of N index regions (``spec.regions``) has ``foreground.model = "regions"`` and
    ``foreground.regions = N``, and keeps the ``[priors.beta_<r>]`` / ``[priors.amp_<r>]`` of
    its regions r <= N.
    """
    import dataclasses

    if spec.signal_model == cfg.signal.model:
        sig_priors = {k: v for k, v in cfg.priors.items()
                      if k != "foreground" and not _is_coeff(k) and _region_of(k) is None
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
    if spec.regions:
        fg = dataclasses.replace(fg, model="regions", regions=int(spec.regions))
    if fg.model == "regions":
        fg_priors.update({k: v for k, v in cfg.priors.items()
                          if (r := _region_of(k)) is not None and r <= fg.regions})
    return dataclasses.replace(cfg, signal=signal, foreground=fg,
                               priors={**sig_priors, **fg_priors})


def _region_of(name: str) -> int | None:
    """r of a regions-family prior name ``beta_<r>`` / ``amp_<r>``, else None."""
    head, _, tail = name.partition("_")
    return int(tail) if head in ("beta", "amp") and tail.isdigit() else None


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

    With ``foreground.model = "regions"`` the rows are labelled by their number of regions and
    there is no degree scan (the family has no degree); ``compare.regions`` adds the scan over
    N (:func:`eorinfer.pipeline.compare_data.regions_specs`). Each model's configuration is
    built once here, so that an invalid one stops the comparison before anything runs.
    """
    if cfg.foreground.model == "regions":
        n = int(cfg.foreground.regions)
        specs = [ModelSpec(regions_label(s.signal_model, n), s.signal_model, s.degree, s.scan,
                           regions=n)
                 for s in grid_specs(cfg.signal.model, cfg.foreground.degree,
                                     cfg.compare.signal_models, ())]
    else:
        specs = grid_specs(cfg.signal.model, cfg.foreground.degree, cfg.compare.signal_models,
                           cfg.compare.degrees)
    specs += foreground_specs(cfg) + regions_specs(cfg)
    for s in specs:
        spec_config(cfg, s)
    return specs


def evidence_sampler(cfg: AnalysisConfig) -> str:
    """The sampler of the comparison's runs: ``sampler.name`` if it gives evidences, else dynesty.

    A plug-in adapter whose class sets ``evidence = True`` (its runs return a nested-sampling
    ln Z and its error, e.g. ``ultranest`` and ``nautilus``) runs the grid when it is
    ``sampler.name``; emcee, ``both`` and other plug-ins leave it to dynesty.

    Parameters
    ----------
    cfg : AnalysisConfig

    Returns
    -------
    str
        A sampler name :func:`eorinfer.samplers.from_config` builds.
    """
    from eorinfer.samplers import get_sampler

    name = cfg.sampler.name
    if samplers.is_builtin(name) or name == "both":
        return "dynesty"
    return name if getattr(get_sampler(name), "evidence", False) is True else "dynesty"


def comparison_sampler(cfg: AnalysisConfig
                       ) -> tuple[str, Sampler | ImportanceReferee, dict[str, Any]]:
    """The sampler of the comparison's runs, its name and the settings the tables record.

    Parameters
    ----------
    cfg : AnalysisConfig

    Returns
    -------
    name : str
        From :func:`evidence_sampler`.
    sampler : Sampler
        Built from ``[compare.sampler]`` by :func:`eorinfer.samplers.from_config`.
    settings : dict
        ``nlive`` and ``dlogz`` for dynesty; for a nested plug-in its name and the scalar
        arguments it was built with (its own ``default_kwargs``).
    """
    from eorinfer.samplers import from_config, sampler_settings

    name = evidence_sampler(cfg)
    if name == "dynesty":
        dyn = sampler_settings(cfg.sampler, cfg.compare.sampler, section="compare.sampler").dynesty
        settings: dict[str, Any] = {"nlive": dyn.nlive, "dlogz": dyn.dlogz}
    sampler = from_config(name, cfg.sampler, cfg.compare.sampler, section="compare.sampler")
    if name != "dynesty":  # a nested plug-in, built with its own default_kwargs
        settings = {"sampler": name, **{k: v for k, v in sampler.kwargs.items()
                                        if isinstance(v, int | float | str | bool)}}
    return name, sampler, settings


def _evidence(problem: Problem, sampler: Sampler | ImportanceReferee, name: str, seed: int
              ) -> tuple[float, float, np.ndarray, tuple[dict[str, float], dict[str, float]]]:
    """One run of ``problem``: ln Z, its error, the best sample, the posterior mean and sd.

    With nothing to sample (no free parameter) the marginal likelihood is Z itself (error 0,
    an empty best sample and no moments).

    Raises
    ------
    ConfigError
        The sampler ``name`` returned no finite ln Z and error.
    """
    if problem.priors.ndim == 0:
        logz = float(problem.likelihood.log_likelihood(problem.priors.full(np.zeros(0))))
        return logz, 0.0, np.zeros(0), ({}, {})
    res = sampler.run(problem.likelihood, problem.priors, seed=seed)
    logz, logzerr = float(res.logz), float(res.logzerr)
    if not (np.isfinite(logz) and np.isfinite(logzerr)):
        raise ConfigError("sampler.name", name, "a sampler whose runs return ln Z "
                          "and its error (eorinfer compare)")
    best = np.asarray(res.samples)[int(np.argmax(res.log_likelihood))]
    return logz, logzerr, best, (dict(zip(res.param_names, res.mean().tolist(), strict=True)),
                                 dict(zip(res.param_names, res.std().tolist(), strict=True)))


PROFILE_FAMILIES = ("maxsmooth",)
"""Foreground families fitted by a profile likelihood: their ln Z is not an evidence."""


def _check_evidence_families(cfg: AnalysisConfig) -> None:
    """Refuse a grid whose ln B would come from a profile likelihood.

    A profile's "evidence" ignores the foreground prior, so its Bayes factor has no meaning.
    """
    for key, models in (("foreground.model", (cfg.foreground.model,)),
                        ("compare.foreground_models", tuple(cfg.compare.foreground_models))):
        bad = [m for m in models if m in PROFILE_FAMILIES]
        if bad:
            raise ConfigError(key, bad[0] if key == "foreground.model" else list(models),
                              "a family with a marginal likelihood for eorinfer compare "
                              "('maxsmooth' is fitted by a profile likelihood, whose ln Z is "
                              "not an evidence; use it with eorinfer fit)")


def compare_from_config(cfg: AnalysisConfig, outdir: str | os.PathLike[str] | None = None,
                        *, data: ObservedSpectrum | None = None,
                        progress: bool = True) -> dict[str, Any]:
    """Run the comparison grid of ``cfg.compare`` and write the tables.

    The runs are dynesty's, or those of a nested plug-in named by ``sampler.name``
    (:func:`evidence_sampler`).

    Parameters
    ----------
    cfg : AnalysisConfig
    outdir : path, optional
        Default ``chains/<name>/compare``.
    data : ObservedSpectrum, optional
        The spectrum (default: the measured spectrum of ``[data]`` when ``data.file`` is set,
        else ``data.nc`` of the run folder ``chains/<name>`` if it exists, else
        :func:`eorinfer.pipeline.observed_data.mock_data` of ``cfg``).
    progress : bool
        One log line per dynesty run on stderr.

    Returns
    -------
    dict
        ``outdir``, ``rows``, ``files``.
    """
    import time

    from eorinfer.pipeline.problem import build_problem
    from eorinfer.utils.console import progress_log

    _check_evidence_families(cfg)
    out = Path(outdir) if outdir is not None else Path("chains") / cfg.name / "compare"
    data = comparison_data(cfg, out) if data is None else data
    specs = comparison_specs(cfg)
    name, sampler, settings = comparison_sampler(cfg)
    problems: dict[tuple[str, float], Any] = {}

    def fit_one(spec: ModelSpec, seed: int, factor: float = 1.0) -> EvidenceRun:
        key = (spec.label, factor)
        if key not in problems:
            scfg = widen_foreground_prior(spec_config(cfg, spec), factor)
            problems[key] = (scfg, build_problem(scfg, data))
        scfg, problem = problems[key]
        # marginalised coefficients (the regions family: its amplitudes), per LST bin
        n_fg = (len(problem.fg_priors) if scfg.foreground.model == "regions"
                else len(problem.sky_model.foreground.param_names)) * max(
            1, int(getattr(problem.likelihood, "n_bins", 1)))
        k = problem.priors.ndim + (n_fg if problem.marginalised else 0)
        t0 = time.perf_counter()
        logz, logzerr, best, moments = _evidence(problem, sampler, name, seed)
        # the information criteria and the rms at the configured prior only
        max_logl, rms = _best_fit(scfg, data, problem, best) if factor == 1.0 else (
            float("nan"), float("nan"))
        return EvidenceRun(spec.label, seed, logz, logzerr, max_logl, int(k),
                           int(np.size(data.t_k)), time.perf_counter() - t0, rms_mk=rms,
                           width_factor=float(factor),
                           signal_mean=moments[0] if problem.priors.ndim else None,
                           signal_sd=moments[1] if problem.priors.ndim else None)

    log = progress_log(progress)
    runs = run_grid(specs, cfg.compare.seeds, fit_one, log)
    # [priors.foreground] does not apply to the regions family: no width reruns of its rows
    widened = [s for s in specs if not _is_regions(cfg, s)]
    for f in cfg.compare.width_factors:
        if float(f) != 1.0:
            runs += run_grid(widened, cfg.compare.seeds[:1],
                             lambda spec, seed, f=float(f): fit_one(spec, seed, f), log)
    rows = compare_table(runs, specs, specs[0].label)
    _mark_unchecked(cfg, rows, specs)
    scan = regions_scan(rows)
    result = write_outputs(cfg, data, out, rows, runs, settings, regions=scan)
    if scan is not None:
        result["regions"] = scan
    if cfg.compare.bands_mhz:
        result["bands"] = band_scan(cfg, data, out, progress=progress)
        result["files"]["bands"] = str(out / "compare_bands.json")
    return result


def _is_regions(cfg: AnalysisConfig, spec: ModelSpec) -> bool:
    """Whether a row of the grid has the regions foreground."""
    return bool(spec.regions) or (spec.foreground or cfg.foreground.model) == "regions"


def _mark_unchecked(cfg: AnalysisConfig, rows: list[dict[str, Any]],
                    specs: Sequence[ModelSpec]) -> None:
    """Rows of the regions family, not rerun at other prior widths: "not checked" (None).

    A row's ln B involves the reference too, so when the reference is such a row every row
    is unchecked.
    """
    regions = {s.label for s in specs if _is_regions(cfg, s)}
    every = specs[0].label in regions
    for row in rows:
        if every or row["model"] in regions:
            row["prior_sensitive"] = None
            row["prior_sensitivity"] = (
                "not checked: the regions foreground has no [priors.foreground] width to "
                "vary; rerun with other [priors.beta_<r>] / [priors.amp_<r>] to check")


def band_scan(cfg: AnalysisConfig, data: ObservedSpectrum, outdir: str | os.PathLike[str], *,
              progress: bool = True) -> list[dict[str, Any]]:
    """ln B(configured signal vs none) in each band of ``compare.bands_mhz``.

    Parameters
    ----------
    cfg : AnalysisConfig
    data : ObservedSpectrum
        The whole spectrum; each band keeps the channels inside it.
    outdir : path
        The comparison folder.
    progress : bool

    Returns
    -------
    list of dict
        One row per band: ``band_mhz``, ``n_channels``, ``ln_b_signal_vs_none``, ``ln_b_err``,
        ``verdict``, ``dBIC_signal_vs_none``, ``rms_signal_mk``, ``rms_none_mk``,
        ``prior_sensitive`` (None: not checked, as for the regions family) and
        ``few_seeds`` (the band's own checks of its ln B).
    """
    import dataclasses

    from eorinfer.inference.measured import subset_spectrum

    out = Path(outdir)
    rows = []
    for lo, hi in cfg.compare.bands_mhz:
        freq = np.asarray(data.freq_mhz)
        keep = (freq >= lo) & (freq <= hi)
        sub = subset_spectrum(data, keep)
        bcfg = dataclasses.replace(
            cfg, compare=dataclasses.replace(cfg.compare, signal_models=("none",), degrees=(),
                                             foreground_models=(), regions=(), bands_mhz=()),
            data=dataclasses.replace(cfg.data, band_mhz=(lo, hi)))
        res = compare_from_config(bcfg, out / f"band_{lo:g}_{hi:g}", data=sub,
                                  progress=progress)
        ref, none = res["rows"][0], next(r for r in res["rows"] if r["signal_model"] == "none")
        ln_b = -float(none["ln_bayes_vs_reference"])
        rows.append({"band_mhz": [float(lo), float(hi)], "n_channels": int(keep.sum()),
                     "ln_b_signal_vs_none": ln_b, "ln_b_err": float(none["ln_bayes_err"]),
                     "verdict": jeffreys(ln_b), "dBIC_signal_vs_none":
                     -float(none["dBIC_vs_reference"]),
                     "rms_signal_mk": ref.get("residual_rms_mk"),
                     "rms_none_mk": none.get("residual_rms_mk"),
                     # the band's own checks of this ln B (prior width, seeds)
                     "prior_sensitive": (None if none.get("prior_sensitive") is None
                                         else bool(none["prior_sensitive"])),
                     "few_seeds": bool(none.get("few_seeds", False))})
    write_bands(rows, out)
    return rows


def _best_fit(cfg: AnalysisConfig, data: ObservedSpectrum, problem: Problem,
              best: np.ndarray) -> tuple[float, float]:
    """Maximum of the full likelihood near ``best`` and the rms (mK) of its residual."""
    import dataclasses

    from eorinfer.inference.fitter import max_full_loglike
    from eorinfer.pipeline.problem import build_problem

    full_cfg = dataclasses.replace(cfg, likelihood=dataclasses.replace(
        cfg.likelihood, marginalise_foreground=False))
    full = build_problem(full_cfg, data)  # the coefficients free, on the same data
    max_logl, theta = max_full_loglike(full, problem, best, return_theta=True)
    n_sky = len(problem.sky_model.param_names)
    joint = full.likelihood  # an LST-resolved fit: every bin's model from its own parameters
    model = (np.stack([problem.sky_model(joint.bin_theta(theta, b)[:n_sky])
                       for b in range(joint.n_bins)])
             if getattr(joint, "n_bins", 1) > 1 else problem.sky_model(theta[:n_sky]))
    rms = 1e3 * float(np.sqrt(np.mean((data.t_k - model) ** 2)))
    return max_logl, rms
