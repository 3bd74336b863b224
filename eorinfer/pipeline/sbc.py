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
spectrum (foreground model + 21 cm model + radiometer noise) and fits it with each sampler of
``sbc.samplers`` (:func:`sbc_sampler`: emcee and dynesty from ``[sampler]`` and
``[sbc.sampler]``, any other adapter the sampler registry knows with its ``default_kwargs``).
With ``foreground.model = "regions"`` the region indices beta_r are sampled parameters: each
draw takes them from their priors with the 21 cm parameters and evaluates the foreground
through the instrument's beam-weighted region templates (:func:`regions_sbc_problem`).
The real fits go through :func:`sampler_posterior` and :func:`sbc_study`, which also serve a
Python-built :class:`~eorinfer.inference.build.Problem` (:func:`problem_sbc`,
:func:`sbc_of_problem`).

The pieces live in one module each: ranks and coverage of draws in
:mod:`~eorinfer.pipeline.sbc_ranks`, the verdict in :mod:`~eorinfer.pipeline.sbc_verdict`,
the files in :mod:`~eorinfer.pipeline.sbc_files`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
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
    from eorinfer.inference.build import Problem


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
    """The adapter ``name`` of an SBC fit, with its settings for SBC.

    emcee and dynesty: ``[sampler]`` with ``[sbc.sampler]`` applied; each one's ``ess_min``
    defaults to ``sbc.n_post`` (a fit must give that many near-independent draws to be
    ranked) unless ``[sbc.sampler]`` sets it. Any other adapter the sampler registry knows
    (a registered plug-in such as ``ultranest`` or ``nautilus``, an ``eorinfer.samplers``
    entry point, ``"package.module:Name"``): the configuration has no settings table for it
    (neither ``[sampler.<name>]`` nor ``[sbc.sampler.<name>]``), so it is built with its
    ``default_kwargs``, as in a fit, with ``ess_min = sbc.n_post`` when it takes that key.

    Parameters
    ----------
    name : str
        A name of ``sbc.samplers``.
    cfg : AnalysisConfig

    Returns
    -------
    Sampler
    """
    from eorinfer.config.core import deep_merge
    from eorinfer.samplers import from_config
    from eorinfer.utils.registry import samplers

    ess = {"ess_min": float(cfg.sbc.n_post)}
    if samplers.is_builtin(name):
        over = deep_merge({"emcee": ess, "dynesty": ess}, cfg.sbc.sampler)
        return from_config(name, cfg.sampler, over, section="sbc.sampler")
    cls = samplers.load(name, "sbc.samplers")
    return cls(**(ess if "ess_min" in cls.default_kwargs else {}))


def sampler_posterior(sampler: Any, n_post: int, name: str = "") -> Callable[
        [Any, np.random.Generator], tuple[FloatArray, bool]]:
    """The ``posterior`` callable of :func:`run_sbc` that fits with a real sampler adapter.

    Each call runs ``sampler`` on ``problem.likelihood`` and ``problem.priors`` (seeded from
    the fit's stream), keeps up to ``n_post`` near-independent draws
    (:func:`~eorinfer.pipeline.sbc_ranks.independent_draws`: MCMC chains thinned by their
    autocorrelation time, nested samples resampled no more often than their Kish ESS) and
    says whether the fit converged (the adapter's ``meta["converged"]``); :func:`run_sbc`
    ranks only converged fits with ``n_post`` draws.

    Parameters
    ----------
    sampler : Sampler
        A built adapter (:func:`sbc_sampler`).
    n_post : int
        Draws per fit used for the ranks.
    name : str
        The sampler's configured name (error messages).

    Returns
    -------
    callable
        ``posterior(problem, rng) -> (draws (m, n_param), converged)`` for any ``problem``
        with ``likelihood`` and ``priors`` (a :class:`~eorinfer.inference.build.Problem`).
    """
    from eorinfer.samplers.factory import run_checked

    label = name or str(getattr(sampler, "name", "") or type(sampler).__name__)

    def posterior(problem: Any, rng: np.random.Generator) -> tuple[FloatArray, bool]:
        res = run_checked(sampler, problem.likelihood, problem.priors, label,
                          seed=int(rng.integers(0, 2**31 - 1)))
        draws, _ = independent_draws(res, n_post, rng)
        return draws, bool(res.meta.get("converged", False))

    return posterior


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

    With ``likelihood.lst_bins`` = K >= 2 every draw is K LST bins: the simulator's K LST
    spectra (``observation.lst_bins`` = K), each projected onto the foreground family (or,
    with ``sbc.foreground = "prior"``, each bin's coefficients drawn from that bin's prior),
    plus the one drawn signal and each bin's own noise
    (:func:`~eorinfer.pipeline.observed_data.mock_lst_data`), fitted jointly.

    With ``foreground.model = "regions"`` the draws are those of :func:`regions_sbc_problem`
    (the region indices drawn from their priors, the foreground evaluated through the
    instrument's templates).

    Raises
    ------
    ConfigError
        Without a 21 cm model, with the foreground not marginalised (a family other than
        ``"regions"``), K >= 2 bins the simulator does not make
        (:func:`~eorinfer.pipeline.observed_data.check_lst_command`) or K >= 2 bins with the
        regions family's free amplitudes; all before any simulation (:func:`check_sbc_config`).
    """
    import dataclasses

    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.pipeline.assemble_simulate import simulate
    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.pipeline.problem import build_problem

    check_sbc_config(cfg)
    if cfg.foreground.model == "regions":
        return regions_sbc_problem(cfg)
    n_bins = int(cfg.likelihood.lst_bins)
    spec = simulate(cfg)
    freq = np.asarray(spec.freq_mhz, float)
    raw = np.asarray(spec.t_lst_k if n_bins >= 2 else spec.t_ant_k, float)
    # The data must come from the model being calibrated: the foreground is the simulated
    # sky (each LST bin's) projected onto the configured foreground family.
    fgb = ForegroundBasis(freq, cfg.foreground.model, cfg.foreground.degree,
                          cfg.foreground.ref_freq_mhz, cfg.foreground.beta)
    sky = np.array([np.asarray(fgb(fgb.least_squares(row, 1e-6 * row)[0][None, :])[0], float)
                    for row in np.atleast_2d(raw)])
    if n_bins < 2:
        sky = sky[0]
    base = mock_data(dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise,
                                                                        inject=False)),
                     sky_k=sky, freq_mhz=freq)
    base_problem = build_problem(cfg, base)
    priors = base_problem.priors
    fg_priors = _bin_foreground_priors(cfg, base, base_problem)

    def draw_prior(rng: np.random.Generator) -> FloatArray:
        return priors.sample(1, rng)[0]

    def draw_foreground(rng: np.random.Generator, k: int) -> FloatArray:
        # coefficients from their prior; a draw giving T <= 0 somewhere (possible for the
        # linear family) is redrawn: the generating prior is truncated to physical skies
        for _ in range(1000):
            a = np.array([p.sample(1, rng)[0] for p in fg_priors[k]])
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
        fg_k = sky
        if cfg.sbc.foreground == "prior":
            fg_k = draw_foreground(rng, 0) if n_bins < 2 else np.array(
                [draw_foreground(rng, k) for k in range(n_bins)])
        return build_problem(c, mock_data(c, sky_k=fg_k, freq_mhz=freq))

    return SbcProblem(draw_prior, simulate_draw, tuple(priors.free_names))


def check_sbc_config(cfg: AnalysisConfig) -> None:
    """The configuration checks of ``eorinfer sbc``, made before anything is computed.

    Parameters
    ----------
    cfg : AnalysisConfig

    Raises
    ------
    ConfigError
        Without a 21 cm model; with ``likelihood.marginalise_foreground = false`` for a family
        other than ``"regions"`` (whose indices are always sampled and ranked, and whose free
        amplitudes may be sampled or marginalised); for K >= 2 LST bins the simulator does not
        make (:func:`~eorinfer.pipeline.observed_data.check_lst_command`), or K >= 2 LST bins
        with the regions family's free amplitudes (which no fit supports).
    """
    from eorinfer.pipeline.observed_data import check_lst_command

    if cfg.signal.model == "none":
        raise ConfigError("signal.model", "none", "a 21 cm model with parameters for SBC")
    regions = cfg.foreground.model == "regions"
    if not regions and not cfg.likelihood.marginalise_foreground:
        raise ConfigError("likelihood.marginalise_foreground", False,
                          "true for SBC (the 21 cm parameters are drawn from their priors; "
                          "the foreground is the simulated sky, marginalised)")
    if regions and cfg.likelihood.lst_bins >= 2 and cfg.foreground.regions_amplitude == "free":
        raise ConfigError("foreground.regions_amplitude", "free", "'fixed' with "
                          "likelihood.lst_bins >= 2 (free amplitudes per LST bin are not "
                          "supported)")
    check_lst_command(cfg, "eorinfer sbc")


def regions_sbc_problem(cfg: AnalysisConfig) -> SbcProblem:
    """Prior draws and simulations of ``foreground.model = "regions"``.

    Every draw takes the free 21 cm parameters and the region indices beta_1..beta_N (and,
    with ``foreground.regions_amplitude = "free"`` sampled, the amplitudes a_r) from the
    problem's priors; marginalised free amplitudes are drawn from their priors
    (``sbc.foreground = "prior"``) or held at a_r = 1 (``"fixed"``). The foreground is
    T_fg(nu; a, beta) of the instrument's beam-weighted region templates
    (:func:`~eorinfer.pipeline.assemble_regions.region_templates`, computed once), to which
    the drawn 21 cm signal and fresh radiometer noise are added
    (:func:`~eorinfer.pipeline.observed_data.mock_data`); the draw is fitted with the
    configured likelihood (:func:`~eorinfer.pipeline.problem.build_problem`). With
    ``likelihood.lst_bins`` = K >= 2 (fixed amplitudes) bin k's foreground is that bin's
    templates at its own drawn indices ``beta_<r>_lst<k>``, the K bins fitted jointly.

    Parameters
    ----------
    cfg : AnalysisConfig
        Checked by :func:`check_sbc_config`.

    Returns
    -------
    SbcProblem
        ``param_names``: the free 21 cm parameters, then the sampled foreground parameters.
    """
    import dataclasses

    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.pipeline.problem import build_problem

    freq = np.asarray(cfg.freqs.grid(), float)
    bases, names = _region_bases(cfg, freq)
    one = len(bases) == 1
    sky0 = np.array([b.templates.temperature(b.templates.beta_mean) for b in bases])
    quiet = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, inject=False))
    base = build_problem(quiet, mock_data(quiet, sky_k=sky0[0] if one else sky0,
                                          freq_mhz=freq))
    priors, signal_names = base.priors, tuple(base.sky_model.signal_names)
    # foreground parameters the fit does not sample (marginalised amplitudes): their priors
    hidden = {n: p for n, p in zip(names[0], base.fg_priors, strict=False)
              if n not in priors.names} if base.marginalised else {}

    def draw_prior(rng: np.random.Generator) -> FloatArray:
        return priors.sample(1, rng)[0]

    def foreground(values: dict[str, float], rng: np.random.Generator) -> FloatArray:
        for _ in range(1000):  # only marginalised amplitudes are redrawn (T <= 0 somewhere)
            extra = {n: (float(p.sample(1, rng)[0]) if cfg.sbc.foreground == "prior" else 1.0)
                     for n, p in hidden.items()}
            every = {**values, **extra}
            t = np.array([np.asarray(b(np.array([every[n] for n in nm])), float)
                          for b, nm in zip(bases, names, strict=True)])
            if np.all(np.isfinite(t)) and np.all(t > 0):
                return t[0] if one else t
            if not hidden:
                break
        raise InputError("the regions foreground of a prior draw has T <= 0 somewhere; "
                         "narrow [priors.beta_<r>] / [priors.amp_<r>]")

    def simulate_draw(theta: FloatArray, rng: np.random.Generator) -> Any:
        values = dict(zip(priors.names, (float(v) for v in priors.full(theta)), strict=True))
        c = dataclasses.replace(
            cfg, signal=dataclasses.replace(cfg.signal, params={n: values[n]
                                                                for n in signal_names}),
            noise=dataclasses.replace(cfg.noise, inject=True,
                                      seed=int(rng.integers(0, 2**31 - 1))))
        return build_problem(c, mock_data(c, sky_k=foreground(values, rng), freq_mhz=freq))

    return SbcProblem(draw_prior, simulate_draw, tuple(priors.free_names))


def _region_bases(cfg: AnalysisConfig,
                  freq: FloatArray) -> tuple[list[Any], list[tuple[str, ...]]]:
    """The regions foreground of each spectrum an SBC draw simulates, and its parameters.

    Parameters
    ----------
    cfg : AnalysisConfig
    freq : ndarray, shape (n_freq,)
        Channels, MHz.

    Returns
    -------
    bases : list of RegionsBasis
        One (the 24 h templates, free amplitudes as configured) for K <= 1; for K >= 2 LST
        bins each bin's templates (fixed amplitudes).
    names : list of tuple of str
        The fit's names of each basis's parameters: ``beta_<r>`` (and ``amp_<r>``), or bin
        k's ``beta_<r>_lst<k>``.
    """
    from eorinfer.foreground.regions import RegionsBasis
    from eorinfer.inference.joint_lst import lst_name
    from eorinfer.pipeline.assemble_regions import region_templates

    n_bins = int(cfg.likelihood.lst_bins)
    if n_bins < 2:
        fgb = RegionsBasis(region_templates(cfg, freq),
                           free_amplitude=cfg.foreground.regions_amplitude == "free")
        return [fgb], [fgb.param_names]
    bases = [RegionsBasis(region_templates(cfg, freq, lst_bin=k)) for k in range(n_bins)]
    return bases, [tuple(lst_name(n, k) for n in b.param_names) for k, b in enumerate(bases)]


def _bin_foreground_priors(cfg: AnalysisConfig, base: Any,
                           problem: Problem) -> list[tuple[Any, ...]]:
    """The foreground-coefficient priors of each LST bin of the noiseless ``base`` data.

    One entry (``problem.fg_priors``, ``problem`` being built on ``base``) for a 24 h
    spectrum or K = 1; for K >= 2 bins each bin's priors as its own 24 h problem resolves
    them (``[priors.foreground]`` on that bin).
    """
    import dataclasses

    from eorinfer.pipeline.problem import build_problem
    from eorinfer.products.observed import LSTSpectra

    if not isinstance(base, LSTSpectra) or base.n_bins < 2:
        return [tuple(problem.fg_priors)]
    day = dataclasses.replace(cfg, likelihood=dataclasses.replace(cfg.likelihood, lst_bins=0))
    return [tuple(build_problem(day, base.bin(k)).fg_priors) for k in range(base.n_bins)]


def problem_sbc(problem: Problem, simulate: Callable[[dict[str, float], np.random.Generator],
                                                     Any]) -> SbcProblem:
    """The SBC pieces of a Python-built :class:`~eorinfer.inference.build.Problem`.

    Each draw takes the free parameters from ``problem.priors``, calls ``simulate`` with every
    parameter of the likelihood by name (fixed ones at their values) and rebuilds the
    problem on the simulated spectrum with the same foreground family, signal model, priors
    (the foreground priors of ``problem`` held as they are, even ``auto_foreground`` ones) and
    treatment of the foreground (:meth:`~eorinfer.inference.build.Problem.from_objects`; the
    regions family's marginalised free amplitudes through
    :class:`~eorinfer.inference.marginal_regions.RegionsAmplitudeLikelihood`).

    Parameters
    ----------
    problem : Problem
        E.g. :meth:`Problem.from_objects` or :meth:`Problem.from_config`; its ``data`` gives
        the channels and the noise sd.
    simulate : callable
        ``simulate(params, rng) -> spectrum``: ``params`` maps each name of
        ``problem.likelihood.param_names`` to its value (float); the spectrum is the
        antenna temperature on ``problem.data.freq_mhz`` in K, shape (n_freq,) (its noise
        sd then ``problem.data.sigma_k``), or an ``ObservedSpectrum``. With the foreground
        marginalised the simulator draws the foreground itself (e.g. from
        ``problem.fg_priors``), so the test covers that prior too.

    Returns
    -------
    SbcProblem
        For :func:`run_sbc` or :func:`sbc_study`.

    Raises
    ------
    InputError
        When a simulated spectrum is not finite or not on the problem's channels.
    """
    import dataclasses

    from eorinfer.products.observed import ObservedSpectrum

    priors, base = problem.priors, problem.data
    n_freq = np.asarray(base.freq_mhz).shape

    def draw_prior(rng: np.random.Generator) -> FloatArray:
        return np.asarray(priors.sample(1, rng)[0], float)

    def simulate_draw(theta: FloatArray, rng: np.random.Generator) -> Any:
        full = np.asarray(priors.full(np.asarray(theta, float)), float).reshape(-1)
        out = simulate(dict(zip(priors.names, (float(v) for v in full), strict=True)), rng)
        data = out if isinstance(out, ObservedSpectrum) else dataclasses.replace(
            base, t_k=np.asarray(out, float), truth=None)
        t = np.asarray(data.t_k, float)
        if t.shape != n_freq or not np.all(np.isfinite(t)):
            raise InputError(f"the SBC simulator returned a spectrum of shape {t.shape} "
                             f"(finite: {bool(np.all(np.isfinite(t)))}); expected {n_freq} "
                             "finite temperatures in K on the problem's channels")
        return _rebuilt(problem, data)

    return SbcProblem(draw_prior, simulate_draw, tuple(priors.free_names))


def _rebuilt(problem: Problem, data: Any) -> Problem:
    """``problem`` on the simulated spectrum ``data``: same model, priors and treatment.

    :meth:`~eorinfer.inference.build.Problem.from_objects` for every family, except the regions
    foreground with marginalised free amplitudes, whose likelihood
    (:class:`~eorinfer.inference.marginal_regions.RegionsAmplitudeLikelihood`, noise sd
    ``data.sigma_k``) that constructor does not build.
    """
    import dataclasses

    sky, priors = problem.sky_model, problem.priors
    if problem.marginalised and getattr(sky.foreground, "free_amplitude", False):
        from eorinfer.inference.marginal_regions import RegionsAmplitudeLikelihood

        like = RegionsAmplitudeLikelihood(data.t_k, sky, np.asarray(data.sigma_k, float),
                                          problem.fg_priors)
        return dataclasses.replace(problem, likelihood=like, data=data)
    return type(problem).from_objects(data, sky.foreground, sky.signal,
                                      priors=dict(priors.priors),
                                      foreground_priors=problem.fg_priors,
                                      marginalise=problem.marginalised)


def sbc_of_problem(problem: Problem, simulate: Callable[[dict[str, float], np.random.Generator],
                                                        Any],
                   samplers: Sequence[str] = ("dynesty",), *, n: int = 100, seed: int = 11,
                   n_post: int = 100, settings: Mapping[str, Any] | None = None,
                   outdir: str | os.PathLike[str] | None = None,
                   plots: bool = False, progress: bool = False) -> dict[str, Any]:
    """SBC of a Python-built problem through the real sampler adapters (the Python route).

    The same study as ``eorinfer sbc`` (:func:`sbc_study`) on ``problem`` with the draws of
    :func:`problem_sbc`; the adapters are those of a configuration whose ``[sbc]`` holds
    ``samplers``, ``n_post`` and ``settings`` (:func:`sbc_sampler`: emcee and dynesty with the
    small SBC defaults, ``ess_min = n_post``; any other registered adapter with its
    ``default_kwargs``).

    Parameters
    ----------
    problem : Problem
    simulate : callable
        ``simulate(params, rng) -> spectrum`` (see :func:`problem_sbc`).
    samplers : sequence of str
        Adapter names the sampler registry knows.
    n : int
        Simulations per sampler.
    seed : int
        Seed of the truths, data and fits.
    n_post : int
        Near-independent draws per fit used for the ranks (>= 10).
    settings : mapping, optional
        ``[sbc.sampler]`` overrides, e.g. ``{"dynesty": {"nlive": 100}}``.
    outdir : path, optional
        Folder of the SBC files; None writes none.
    plots : bool
        Draw the figures (with ``outdir``).
    progress : bool
        Show the draws done on stderr.

    Returns
    -------
    dict
        ``rows``, ``verdict``, ``n_skipped``, ``results`` (the :class:`SbcResult` of each
        sampler), and with ``outdir`` the ``files``.

    Raises
    ------
    ConfigError
        For an unknown sampler or setting (naming ``sbc.samplers`` / ``sbc.sampler.*``).

    Examples
    --------
    >>> out = sbc_of_problem(problem, simulate, ["dynesty"], n=100)  # doctest: +SKIP
    >>> out["verdict"]["verdict"]                                    # doctest: +SKIP
    'pass'
    """
    from eorinfer.config import config_from_dict

    sbc: dict[str, Any] = {"samplers": list(samplers), "n_post": int(n_post)}
    if settings:
        sbc["sampler"] = dict(settings)
    cfg = config_from_dict({"name": "sbc_problem", "sbc": sbc})
    adapters = {name: sbc_sampler(name, cfg) for name in cfg.sbc.samplers}
    return sbc_study(problem_sbc(problem, simulate), adapters, n, seed, outdir,
                     n_post=cfg.sbc.n_post, progress=progress, plots=plots)


def sbc_from_config(cfg: AnalysisConfig, outdir: str | os.PathLike[str] | None = None, *,
                    progress: bool = True, plots: bool = True) -> dict[str, Any]:
    """SBC of the configured inference, for every sampler of ``cfg.sbc.samplers``.

    The noiseless sky spectrum is simulated once with the configured beam and projected onto
    the foreground family (the foreground, fixed); each draw takes the free 21 cm parameters
    from their priors, injects that signal and a fresh noise realisation
    (:func:`eorinfer.pipeline.observed_data.mock_data`), builds the likelihood and priors
    (:func:`eorinfer.pipeline.problem.build_problem`) and fits with each sampler
    (:func:`sbc_sampler`: emcee, dynesty or any adapter the sampler registry knows). Keep the
    model fast: a phenomenological 21 cm model and ``likelihood.marginalise_foreground =
    true`` (a linear foreground family makes the marginalisation exact and cheap). With
    ``likelihood.lst_bins`` = K >= 2 (and ``observation.lst_bins`` = K, checked before any
    simulation) every draw is K LST bins fitted jointly (:func:`sbc_problem`). The regions
    foreground draws its indices from their priors instead (:func:`regions_sbc_problem`;
    each LST bin's own for K >= 2); it needs no marginalisation (fixed amplitudes have no
    linear coefficient; free ones may be sampled or marginalised). The configuration is
    checked first (:func:`check_sbc_config`).

    Parameters
    ----------
    cfg : AnalysisConfig
        ``[sbc]`` holds the number of draws, the seed and the samplers, ``[sbc.sampler]`` the
        (small) emcee and dynesty settings that override ``[sampler]``.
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
        ``outdir``, ``rows`` (the table), ``verdict``, ``n_skipped``, ``files``.
    """
    check_sbc_config(cfg)  # before any simulation
    out = Path(outdir) if outdir is not None else Path("chains") / cfg.name / "sbc"
    prob = sbc_problem(cfg)
    adapters = {name: sbc_sampler(name, cfg) for name in cfg.sbc.samplers}
    done = sbc_study(prob, adapters, cfg.sbc.n, cfg.sbc.seed, out, n_post=cfg.sbc.n_post,
                     note=_note(cfg), progress=progress, plots=plots)
    del done["results"]  # the CLI prints this dict as JSON
    return done


def sbc_study(prob: SbcProblem, adapters: Mapping[str, Any], n: int,
              seed: np.random.Generator | int | None,
              outdir: str | os.PathLike[str] | None, *,
              n_post: int = 100, note: str = "", progress: bool = False,
              plots: bool = True) -> dict[str, Any]:
    """SBC of ``prob`` through each sampler adapter, the files and the verdict.

    Every sampler sees the same truths and data (the same ``seed``); each fit goes through
    :func:`sampler_posterior` (near-independent draws, unconverged fits skipped and
    counted).

    Parameters
    ----------
    prob : SbcProblem
        Prior draws and simulations; ``simulate`` returns an object with ``likelihood`` and
        ``priors`` (a :class:`~eorinfer.inference.build.Problem`, or :func:`problem_sbc`).
    adapters : mapping of str -> Sampler
        Built adapters by configured name (results and files are labelled by the name's file
        stem, :func:`eorinfer.samplers.factory.result_stem`).
    n : int
        Simulations per sampler.
    seed : Generator or int
        Seed of the truths, data and fits.
    outdir : path or None
        Folder of ``sbc.json``, ``sbc.csv``, ``sbc.md`` and the figures (created); None
        writes no file.
    n_post : int
        Near-independent draws per fit used for the ranks.
    note : str
        Caveat written into ``sbc.md``.
    progress : bool
        Show the draws done on stderr.
    plots : bool
        Draw the figures.

    Returns
    -------
    dict
        ``outdir`` (None without one), ``rows`` (the table), ``verdict``, ``n_skipped``,
        ``files`` (empty without ``outdir``), ``results`` (the :class:`SbcResult` of each
        sampler).

    Raises
    ------
    ConfigError
        For no adapter, or two names with the same file stem (before any fit).
    """
    from eorinfer.samplers.factory import result_stem
    from eorinfer.utils.console import progress_meter

    labels = {name: result_stem(name) for name in adapters}
    if not labels or len(set(labels.values())) < len(labels):
        raise ConfigError("sbc.samplers", list(adapters), "one or more samplers whose result "
                          f"file stems differ (stems: {', '.join(labels.values())})")
    # one integer seed: every sampler gets the same truths and data
    base = seed if isinstance(seed, int) else int(as_rng(seed).integers(0, 2**62))
    results = []
    for name, sampler in adapters.items():
        posterior = sampler_posterior(sampler, n_post, name)
        with progress_meter(f"sbc {labels[name]}", n, enabled=progress, unit="draw") as meter:
            results.append(run_sbc(prob.draw_prior, prob.simulate, posterior, n, base,
                                   param_names=prob.param_names, n_post=n_post,
                                   sampler=labels[name],
                                   progress=lambda i, n, meter=meter: meter(i)))
    verdict = sbc_verdict(results)
    files: dict[str, Path] = {}
    if outdir is not None:
        Path(outdir).mkdir(parents=True, exist_ok=True)
        files = write_sbc(results, outdir, note=note, plots=plots)
        if plots:
            files.update(ecdf_figures(results, verdict, outdir))
    return {"outdir": None if outdir is None else str(outdir),
            "rows": [r for res in results for r in res.table()], "verdict": verdict,
            "n_skipped": {r.sampler: r.n_skipped for r in results},
            "files": {k: str(v) for k, v in files.items()}, "results": results}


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
    if cfg.foreground.model == "regions":
        fg_note = (f"Foreground: {cfg.foreground.regions} index region(s) through the beam "
                   f"({cfg.foreground.regions_amplitude} amplitudes), the indices beta_r "
                   "drawn from their priors for every draw and ranked")
        if cfg.foreground.regions_amplitude == "free" and cfg.likelihood.marginalise_foreground:
            fg_note += (", the marginalised amplitudes " + (
                "drawn from their priors" if cfg.sbc.foreground == "prior" else "held at 1"))
    elif cfg.sbc.foreground == "prior":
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
    if cfg.likelihood.lst_bins >= 2:
        fg_note = (f"{cfg.likelihood.lst_bins} LST bins fitted jointly (one 21 cm signal, each "
                   f"bin's own foreground and noise, likelihood.lst_noise = "
                   f"'{cfg.likelihood.lst_noise}'). " + fg_note + " (each bin's own)")
    return (fg_note + "; 21 cm parameters drawn from their priors; fresh radiometer noise "
            "per draw. Only converged fits with n_post near-independent draws are ranked. "
            "Coverage errors are binomial, sqrt(l (1 - l) / n); the verdict uses exact "
            "Clopper-Pearson intervals and simultaneous ECDF bands, Bonferroni-corrected.")
