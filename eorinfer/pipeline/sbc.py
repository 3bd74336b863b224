"""Simulation-based calibration (Talts et al. 2018) of the inference, with tests that can fail.

The kernel is model-agnostic: :func:`run_sbc` draws theta from the prior, simulates data,
obtains posterior draws and records, per parameter, the rank of the true value among the
draws and whether the central credible intervals at ``LEVELS`` contain it. For a calibrated
inference the ranks are uniform on 0..n_post and each interval covers the truth with its
nominal probability.

What counts, and how it is judged:

- **only converged fits count**: a posterior callable may return ``(draws, converged)``; an
  unconverged fit is skipped and counted (``n_skipped``), never ranked;
- **near-independent draws**: the ranks use ``n_post`` draws that are close to independent
  (:func:`~eorinfer.pipeline.sbc_ranks.independent_draws`: MCMC chains thinned by their
  autocorrelation time, weighted nested samples resampled multinomially no more often than
  their Kish ESS), since autocorrelated or duplicated draws make rank histograms lumpy;
- **simultaneous ECDF band** (Saeilynoja, Buerkner & Vehtari 2022, the simulation method):
  the ECDF of the ranks must stay inside a band that holds for all rank thresholds at once
  with probability 1 - alpha_ecdf under uniformity (no binning choice);
- **exact binomial coverage**: the coverage of the central rank interval [a, L - a] at each
  level (whose probability under calibration is exactly (L - 2a + 1) / (L + 1) for L =
  n_post draws, unlike sample-quantile intervals of finitely many draws), with
  Clopper-Pearson intervals at the Bonferroni-corrected level alpha_cov / (n_levels x n_param
  x n_samplers);
- the verdict (:func:`~eorinfer.pipeline.sbc_verdict.sbc_verdict`) fails if any ECDF
  leaves its band (each at alpha_ecdf / (n_param x n_samplers)) or any nominal level is
  outside its coverage interval. With the defaults alpha_ecdf = alpha_cov = 0.025 a
  calibrated inference is flagged at most 5 % of the time.

:func:`sbc_from_config` plugs the package's own pieces into that kernel: each draw takes the
free 21 cm parameters *and the foreground coefficients* from their priors, simulates the
spectrum (foreground model + 21 cm model + radiometer noise) and fits it with each sampler
built by :func:`eorinfer.samplers.from_config` from ``[sampler]`` and ``[sbc.sampler]``.

The pieces live in one module each: ranks and coverage of draws in
:mod:`~eorinfer.pipeline.sbc_ranks`, the verdict in :mod:`~eorinfer.pipeline.sbc_verdict`,
the files in :mod:`~eorinfer.pipeline.sbc_files`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.pipeline.sbc_files import write_sbc
from eorinfer.pipeline.sbc_ranks import LEVELS, SbcResult, covered, independent_draws, ranks_of
from eorinfer.pipeline.sbc_verdict import sbc_verdict
from eorinfer.utils.random import as_rng

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig


def run_sbc(draw_prior: Callable[[np.random.Generator], FloatArray],
            simulate: Callable[[FloatArray, np.random.Generator], Any],
            posterior: Callable[[Any, np.random.Generator], FloatArray],
            n: int, rng: np.random.Generator | int | None, *,
            param_names: Sequence[str], n_post: int = 100, sampler: str = "",
            levels: Sequence[float] = LEVELS,
            progress: Callable[[int, int], None] | None = None) -> SbcResult:
    """The SBC loop: prior draw, simulation, fit, rank; ``n`` times.

    Parameters
    ----------
    draw_prior : callable
        ``draw_prior(rng) -> theta`` (n_param,).
    simulate : callable
        ``simulate(theta, rng) -> data``.
    posterior : callable
        ``posterior(data, rng) -> draws`` (m, n_param), equal-weight; thinned here to
        ``n_post`` draws (evenly spaced, which also reduces autocorrelation of MCMC draws).
    n : int
        Number of simulations (>= 1).
    rng : Generator or seed
    param_names : sequence of str
    n_post : int
        Posterior draws used for the ranks.
    sampler : str
        Label stored in the result.
    levels : sequence of float
        Credible levels for the coverage.
    progress : callable, optional
        ``progress(i, n)`` after each draw.

    Returns
    -------
    SbcResult
    """
    if n < 1:
        raise ConfigError("sbc.n", n, "an integer >= 1")
    # Two independent streams per draw: one for the prior draw and the simulation, one for
    # the fit. The same seed therefore gives the same truths and data to every sampler.
    seeds = as_rng(rng).integers(0, 2**62, size=(n, 2))
    names = tuple(param_names)
    ranks, truths = [], []
    hits: dict[float, list[np.ndarray]] = {float(lv): [] for lv in levels}
    t0 = time.perf_counter()
    skipped = 0
    for i in range(n):
        sim_rng = np.random.default_rng(seeds[i, 0])
        theta = np.asarray(draw_prior(sim_rng), float)
        data = simulate(theta, sim_rng)
        out = posterior(data, np.random.default_rng(seeds[i, 1]))
        converged = True
        if isinstance(out, tuple):
            out, converged = out
        draws = np.asarray(out, float)
        if draws.ndim != 2 or draws.shape[1] != len(names):
            raise InputError(f"posterior returned draws of shape {draws.shape}, expected "
                             f"(m, {len(names)})")
        if not converged or draws.shape[0] < n_post:
            skipped += 1  # an unconverged fit, or too few independent draws, is not ranked
            if progress is not None:
                progress(i + 1, n)
            continue
        if draws.shape[0] > n_post:
            idx = np.linspace(0, draws.shape[0] - 1, n_post).round().astype(int)
            draws = draws[idx]
        ranks.append(ranks_of(theta, draws))
        truths.append(theta)
        for lv in hits:
            hits[lv].append(covered(theta, draws, lv))
        if progress is not None:
            progress(i + 1, n)
    n_par = len(names)
    return SbcResult(sampler=sampler, param_names=names,
                     ranks=np.array(ranks, dtype=np.int64).reshape(-1, n_par),
                     n_post=int(n_post),
                     hits={lv: np.array(h, dtype=bool).reshape(-1, n_par)
                           for lv, h in hits.items()},
                     truths=np.array(truths).reshape(-1, n_par), wall_s=time.perf_counter() - t0,
                     n_skipped=skipped)


# --------------------------------------------------------------------------- from a config


def sbc_sampler(name: str, cfg: AnalysisConfig) -> Any:
    """The adapter ``name`` of an SBC fit: ``[sampler]`` with ``[sbc.sampler]`` applied.

    Each sampler's ``ess_min`` defaults to ``sbc.n_post`` (a fit must give that many
    near-independent draws to be ranked) unless ``[sbc.sampler]`` sets it.
    """
    from eorinfer.config.core import deep_merge
    from eorinfer.samplers import from_config

    ess = {"ess_min": float(cfg.sbc.n_post)}
    over = deep_merge({"emcee": ess, "dynesty": ess}, cfg.sbc.sampler)
    return from_config(name, cfg, over, section="sbc.sampler")


@dataclass(frozen=True)
class SbcProblem:
    """The pieces :func:`run_sbc` needs for a configuration.

    Attributes
    ----------
    draw_prior : callable
        ``draw_prior(rng) -> theta`` of the free 21 cm parameters.
    simulate : callable
        ``simulate(theta, rng) -> Problem`` (the likelihood and priors on mock data).
    param_names : tuple of str
    """

    draw_prior: Callable[[np.random.Generator], FloatArray]
    simulate: Callable[[FloatArray, np.random.Generator], Any]
    param_names: tuple[str, ...]


def sbc_problem(cfg: AnalysisConfig) -> SbcProblem:
    """Prior draws and simulations of the configured inference (see :func:`sbc_from_config`).

    Raises
    ------
    ConfigError
        Without a 21 cm model, or with the foreground not marginalised.
    """
    import dataclasses

    from eorinfer.inference.build import build_problem
    from eorinfer.inference.data import mock_data
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.simulate import simulate

    if cfg.signal.model == "none":
        raise ConfigError("signal.model", "none", "a 21 cm model with parameters for SBC")
    if not cfg.likelihood.marginalise_foreground:
        raise ConfigError("likelihood.marginalise_foreground", False,
                          "true for SBC (the 21 cm parameters are drawn from their priors; "
                          "the foreground is the simulated sky, marginalised)")
    spec = simulate(cfg)
    freq, sky = np.asarray(spec.freq_mhz, float), np.asarray(spec.t_ant_k, float)
    # The data must come from the model being calibrated: the foreground is the simulated
    # sky projected onto the configured foreground family (its least-squares fit).
    fgb = ForegroundBasis(freq, cfg.foreground.model, cfg.foreground.degree,
                          cfg.foreground.ref_freq_mhz, cfg.foreground.beta)
    sky = np.asarray(fgb(fgb.least_squares(sky, 1e-6 * sky)[0][None, :])[0], float)
    base = mock_data(dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise,
                                                                        inject=False)),
                     sky_k=sky, freq_mhz=freq)
    base_problem = build_problem(cfg, base)
    priors = base_problem.priors
    fg_priors = base_problem.fg_priors

    def draw_prior(rng: np.random.Generator) -> FloatArray:
        return priors.sample(1, rng)[0]

    def draw_foreground(rng: np.random.Generator) -> FloatArray:
        # coefficients from their prior; a draw giving T <= 0 somewhere (possible for the
        # linear family) is redrawn: the generating prior is truncated to physical skies
        for _ in range(1000):
            a = np.array([p.sample(1, rng)[0] for p in fg_priors])
            t = np.asarray(fgb(a[None, :])[0], float)
            if np.all(np.isfinite(t)) and np.all(t > 0):
                return t
        raise InputError("the foreground prior gives T <= 0 in 1000 draws out of 1000; "
                         "narrow [priors.foreground]")

    def simulate_draw(theta: FloatArray, rng: np.random.Generator) -> Any:
        full = priors.full(theta)
        params = dict(zip(priors.names, (float(v) for v in full), strict=True))
        c = dataclasses.replace(
            cfg, signal=dataclasses.replace(cfg.signal, params=params),
            noise=dataclasses.replace(cfg.noise, inject=True,
                                      seed=int(rng.integers(0, 2**31 - 1))))
        fg_k = draw_foreground(rng) if cfg.sbc.foreground == "prior" else sky
        return build_problem(c, mock_data(c, sky_k=fg_k, freq_mhz=freq))

    return SbcProblem(draw_prior, simulate_draw, tuple(priors.free_names))


def sbc_from_config(cfg: AnalysisConfig, outdir: str | os.PathLike[str] | None = None, *,
                    progress: bool = True, plots: bool = True) -> dict[str, Any]:
    """SBC of the configured inference, for every sampler of ``cfg.sbc.samplers``.

    The noiseless sky spectrum is simulated once with the configured beam and projected onto
    the foreground family (the foreground, fixed); each draw takes the free 21 cm parameters
    from their priors, injects that signal and a fresh noise realisation
    (:func:`eorinfer.inference.data.mock_data`), builds the likelihood and priors
    (:func:`eorinfer.inference.build.build_problem`) and fits. Keep the model fast: a
    phenomenological 21 cm model and ``likelihood.marginalise_foreground = true`` (a linear
    foreground family makes the marginalisation exact and cheap).

    Parameters
    ----------
    cfg : AnalysisConfig
        ``[sbc]`` holds the number of draws and the seed, ``[sbc.sampler]`` the (small)
        sampler settings that override ``[sampler]``.
    outdir : path, optional
        Default ``chains/<name>/sbc``.
    progress : bool
        Show the draws done on stderr: a tqdm bar on a terminal, one line per 30 s in a log
        (:func:`~eorinfer.utils.console.progress_meter`).
    plots : bool
        Draw the rank-histogram, coverage and rank-ECDF-difference figures (the tables and the
        verdict are written either way).

    Returns
    -------
    dict
        ``outdir``, ``rows`` (the table), ``files``.
    """
    from eorinfer.utils.console import progress_meter

    out = Path(outdir) if outdir is not None else Path("chains") / cfg.name / "sbc"
    out.mkdir(parents=True, exist_ok=True)
    prob = sbc_problem(cfg)
    results = []
    for name in cfg.sbc.samplers:
        sampler = sbc_sampler(name, cfg)

        def posterior(problem: Any, rng: np.random.Generator, sampler: Any = sampler) -> Any:
            res = sampler.run(problem.likelihood, problem.priors,
                              seed=int(rng.integers(0, 2**31 - 1)))
            draws, _ = independent_draws(res, cfg.sbc.n_post, rng)
            return draws, bool(res.meta.get("converged", False))

        with progress_meter(f"sbc {name}", cfg.sbc.n, enabled=progress, unit="draw") as meter:
            results.append(run_sbc(prob.draw_prior, prob.simulate, posterior, cfg.sbc.n,
                                   cfg.sbc.seed, param_names=prob.param_names,
                                   n_post=cfg.sbc.n_post, sampler=name,
                                   progress=lambda i, n, meter=meter: meter(i)))
    files = write_sbc(results, out, note=_note(cfg), plots=plots)
    verdict = sbc_verdict(results)
    if plots:
        files.update(ecdf_figures(results, verdict, out))
    return {"outdir": str(out), "rows": [r for res in results for r in res.table()],
            "verdict": verdict,
            "n_skipped": {r.sampler: r.n_skipped for r in results},
            "files": {k: str(v) for k, v in files.items()}}


def ecdf_figures(results: Sequence[SbcResult], verdict: dict[str, Any],
                 outdir: str | os.PathLike[str]) -> dict[str, Path]:
    """Draw ``sbc_ecdf_<sampler>.png``: rank ECDF minus uniform in the verdict's own band.

    Parameters
    ----------
    results : sequence of SbcResult
    verdict : dict
        :func:`~eorinfer.pipeline.sbc_verdict.sbc_verdict` of ``results``: each sampler's
        band is drawn from the ``ecdf_gamma`` of its rows (the band the verdict tested).
    outdir : path

    Returns
    -------
    dict of str -> pathlib.Path
        ``ecdf_<sampler>`` for every sampler with ranked draws.
    """
    from eorinfer.report.sbc_plots import plot_rank_ecdf

    n_tests = sum(len(r.param_names) for r in results) or 1
    level = 1.0 - float(verdict["alpha_ecdf"]) / n_tests
    files: dict[str, Path] = {}
    for r in results:
        gammas = [row["ecdf_gamma"] for row in verdict["rows"] if row["sampler"] == r.sampler]
        if r.n_draws == 0 or not gammas:
            continue
        files[f"ecdf_{r.sampler}"] = plot_rank_ecdf(
            {n: r.ranks[:, j] for j, n in enumerate(r.param_names)}, r.n_post,
            float(gammas[0]), Path(outdir) / f"sbc_ecdf_{r.sampler}.png",
            title=f"SBC rank ECDF - uniform, {r.sampler}, {r.n_draws} draws",
            band_level=level)
    return files


def _note(cfg: AnalysisConfig) -> str:
    """The caveat of an SBC table: how the foreground and the 21 cm parameters were drawn."""
    if cfg.sbc.foreground == "prior":
        fg_note = (f"Foreground ({cfg.foreground.model}, degree {cfg.foreground.degree}): "
                   "coefficients drawn from their prior for every draw")
        if cfg.priors.get("foreground") is not None and \
                cfg.priors["foreground"].dist == "auto_foreground":
            fg_note += (" (auto_foreground is centred on the data: the generating prior is "
                        "the one resolved on the noiseless projected sky, each fit re-centres "
                        "on its own data, so the test is approximate for this prior)")
    else:
        fg_note = ("Foreground: the simulated sky spectrum projected onto the foreground "
                   f"model ({cfg.foreground.model}, degree {cfg.foreground.degree}), held "
                   "fixed across draws (sbc.foreground = 'fixed')")
    return (fg_note + "; 21 cm parameters drawn from their priors; fresh radiometer noise "
            "per draw. Only converged fits with n_post near-independent draws are ranked. "
            "Coverage errors are binomial, sqrt(l (1 - l) / n); the verdict uses exact "
            "Clopper-Pearson intervals and simultaneous ECDF bands, Bonferroni-corrected.")
