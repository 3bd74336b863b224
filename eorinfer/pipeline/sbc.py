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
  (:func:`independent_draws`: MCMC chains thinned by their autocorrelation time, weighted
  nested samples resampled multinomially no more often than their Kish ESS), since
  autocorrelated or duplicated draws make rank histograms lumpy;
- **simultaneous ECDF band** (Saeilynoja, Buerkner & Vehtari 2022, the simulation method):
  the ECDF of the ranks must stay inside a band that holds for all rank thresholds at once
  with probability 1 - alpha_ecdf under uniformity (no binning choice);
- **exact binomial coverage**: the coverage of the central rank interval [a, L - a] at each
  level (whose probability under calibration is exactly (L - 2a + 1) / (L + 1) for L =
  n_post draws, unlike sample-quantile intervals of finitely many draws), with
  Clopper-Pearson intervals at the Bonferroni-corrected level alpha_cov / (n_levels x n_param
  x n_samplers);
- the verdict (:func:`sbc_verdict`) fails if any ECDF leaves its band (each at alpha_ecdf /
  (n_param x n_samplers)) or any nominal level is outside its coverage interval. With the
  defaults alpha_ecdf = alpha_cov = 0.025 a calibrated inference is flagged at most 5 % of
  the time.

:func:`sbc_from_config` plugs the package's own pieces into that kernel: each draw takes the
free 21 cm parameters *and the foreground coefficients* from their priors, simulates the
spectrum (foreground model + 21 cm model + radiometer noise) and fits it with each sampler.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.io import atomic_write_text
from eorinfer.utils.random import as_rng

LEVELS = (0.5, 0.68, 0.9, 0.95)
ALPHA_ECDF = 0.025
ALPHA_COVERAGE = 0.025


def independent_draws(result: Any, n: int, rng: np.random.Generator) -> tuple[FloatArray, int]:
    """Up to ``n`` nearly independent posterior draws of a sampler result.

    Weighted (nested) samples: a multinomial resample of min(n, Kish ESS) draws. MCMC draws
    (chain-major, ``n_chains`` chains): each chain thinned by ceil(max tau / thin) steps, then
    a random subset of n.

    Parameters
    ----------
    result : Result
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    draws : ndarray, shape (m, n_param)
    m : int
        Number of draws, <= n.
    """
    x = np.asarray(result.samples)
    if result.is_weighted:
        m = int(min(n, max(1, np.floor(result.ess()))))
        idx = rng.choice(x.shape[0], size=m, replace=True, p=result.weights)
        return x[idx], m
    tau = np.asarray(result.meta.get("tau") or [1.0], float)
    thin_done = max(int(result.meta.get("thin", 1)), 1)
    step = max(1, int(np.ceil(np.nanmax(tau) / thin_done)))
    n_ch = max(int(result.n_chains), 1)
    per = x.shape[0] // n_ch
    kept = x[: n_ch * per].reshape(n_ch, per, -1)[:, ::step].reshape(-1, x.shape[1])
    m = int(min(n, kept.shape[0]))
    return kept[rng.choice(kept.shape[0], size=m, replace=False)], m


_GAMMA_CACHE: dict[tuple[int, int, float, int, int], float] = {}


def ecdf_band_gamma(n: int, n_post: int, alpha: float, seed: int = 0,
                    n_sim: int = 2000) -> float:
    """Adjusted pointwise level gamma of the simultaneous ECDF band (simulation method).

    For ``n`` ranks uniform on 0..n_post, the band at threshold k is the central
    (1 - gamma) binomial interval of n F_k ~ Binomial(n, k / (n_post + 1)); gamma is chosen
    so that the whole ECDF stays inside with probability 1 - alpha. Deterministic for a given
    ``seed`` (results are cached).
    """
    key = (int(n), int(n_post), float(alpha), int(seed), int(n_sim))
    if key not in _GAMMA_CACHE:
        sims = np.random.default_rng(seed).integers(0, n_post + 1, size=(n_sim, n))
        _GAMMA_CACHE[key] = float(np.quantile([_min_tail_prob(r, n_post) for r in sims],
                                              alpha))
    return _GAMMA_CACHE[key]


def _min_tail_prob(ranks: np.ndarray, n_post: int) -> float:
    from scipy import stats

    n = ranks.size
    k = np.arange(1, n_post + 1)
    z = k / (n_post + 1)
    counts = np.searchsorted(np.sort(ranks), k, side="left")  # number of ranks < k
    lo = stats.binom.cdf(counts, n, z)
    hi = stats.binom.sf(counts - 1, n, z)
    return float(np.min(2 * np.minimum(lo, hi)))


def clopper_pearson(k: int, n: int, alpha: float) -> tuple[float, float]:
    """Exact (Clopper-Pearson) 1 - alpha interval of a binomial proportion k / n."""
    from scipy import stats

    lo = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


def ranks_of(truth: FloatArray, draws: FloatArray) -> np.ndarray:
    """Rank of each true value among posterior draws (number of draws below it).

    Parameters
    ----------
    truth : ndarray, shape (n_param,)
    draws : ndarray, shape (n_post, n_param)

    Returns
    -------
    ndarray of int, shape (n_param,)
        Values in 0..n_post.
    """
    return np.sum(np.asarray(draws) < np.asarray(truth)[None, :], axis=0).astype(np.int64)


def covered(truth: FloatArray, draws: FloatArray, level: float) -> np.ndarray:
    """Whether the central ``level`` credible interval of the draws contains the truth.

    Parameters
    ----------
    truth : ndarray, shape (n_param,)
    draws : ndarray, shape (n_post, n_param)
    level : float
        In (0, 1).

    Returns
    -------
    ndarray of bool, shape (n_param,)
    """
    lo, hi = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return (truth >= lo) & (truth <= hi)


@dataclass(frozen=True)
class SbcResult:
    """Ranks and interval coverage of one sampler over ``n_draws`` simulations.

    Attributes
    ----------
    sampler : str
    param_names : tuple of str
    ranks : ndarray of int, shape (n_draws, n_param)
    n_post : int
        Posterior draws per fit (ranks run 0..n_post).
    hits : dict of float -> ndarray of bool, shape (n_draws, n_param)
        Whether each level's central interval covered the truth.
    truths : ndarray, shape (n_draws, n_param)
    wall_s : float
    meta : dict
    n_skipped : int
        Fits not counted (not converged, or fewer than n_post near-independent draws).
    """

    sampler: str
    param_names: tuple[str, ...]
    ranks: np.ndarray
    n_post: int
    hits: dict[float, np.ndarray]
    truths: FloatArray
    wall_s: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)
    n_skipped: int = 0

    @property
    def n_draws(self) -> int:
        """Number of simulations."""
        return int(self.ranks.shape[0])

    def coverage(self, level: float) -> FloatArray:
        """Empirical coverage per parameter, shape (n_param,)."""
        return self.hits[level].mean(axis=0)

    def coverage_error(self, level: float) -> float:
        """Binomial standard error of the coverage at the nominal level."""
        return float(np.sqrt(level * (1 - level) / self.n_draws))

    def ecdf_min_tail_prob(self) -> FloatArray:
        """Smallest two-sided pointwise binomial tail probability of each rank ECDF."""
        return np.array([_min_tail_prob(self.ranks[:, j], self.n_post)
                         for j in range(self.ranks.shape[1])])

    def uniformity_pvalues(self, n_bins: int = 10) -> FloatArray:
        """Chi-square p-value of the rank histogram against uniform, per parameter."""
        from scipy import stats

        edges = np.linspace(0, self.n_post + 1, n_bins + 1)
        out = []
        for j in range(self.ranks.shape[1]):
            counts, _ = np.histogram(self.ranks[:, j], bins=edges)
            out.append(stats.chisquare(counts).pvalue)
        return np.array(out)

    def table(self) -> list[dict[str, Any]]:
        """One row per parameter: coverage at each level with its error, rank p-value."""
        pv = self.uniformity_pvalues()
        rows = []
        for j, name in enumerate(self.param_names):
            row: dict[str, Any] = {"sampler": self.sampler, "parameter": name,
                                   "n_draws": self.n_draws}
            for lv in LEVELS:
                if lv in self.hits:
                    row[f"coverage_{int(lv * 100)}"] = float(self.coverage(lv)[j])
                    row[f"err_{int(lv * 100)}"] = self.coverage_error(lv)
            row["rank_uniform_p"] = float(pv[j])
            rows.append(row)
        return rows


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


def sbc_verdict(results: Sequence[SbcResult], alpha_ecdf: float = ALPHA_ECDF,
                alpha_coverage: float = ALPHA_COVERAGE, seed: int = 0) -> dict[str, Any]:
    """Pass / fail of a set of SBC results with the multiple-testing correction.

    Parameters
    ----------
    results : sequence of SbcResult
        One per sampler.
    alpha_ecdf : float
        Family-wise level of the simultaneous ECDF tests (Bonferroni over parameters and
        samplers).
    alpha_coverage : float
        Family-wise level of the coverage tests (Bonferroni over levels, parameters,
        samplers).
    seed : int
        Seed of the band simulation.

    Returns
    -------
    dict
        ``verdict`` ("pass" / "fail"), ``flagged`` (list of "sampler/parameter: reason"),
        ``rows`` (per sampler and parameter: ECDF gamma and band check, coverage intervals),
        ``alpha_ecdf``, ``alpha_coverage``.
    """
    n_tests = sum(len(r.param_names) for r in results) or 1
    flagged, rows = [], []
    for r in results:
        if r.n_draws == 0:
            flagged.append(f"{r.sampler}: no converged fit to rank ({r.n_skipped} skipped)")
            continue
        gamma = ecdf_band_gamma(r.n_draws, r.n_post, alpha_ecdf / n_tests, seed)
        levels = sorted(r.hits)
        a_cov = alpha_coverage / (n_tests * max(len(levels), 1))
        p_min = r.ecdf_min_tail_prob()
        for j, name in enumerate(r.param_names):
            row: dict[str, Any] = {"sampler": r.sampler, "parameter": name,
                                   "n_draws": r.n_draws, "n_skipped": r.n_skipped,
                                   "ecdf_gamma": gamma, "ecdf_min_tail_p": float(p_min[j]),
                                   "ecdf_inside_band": bool(p_min[j] >= gamma)}
            if not row["ecdf_inside_band"]:
                flagged.append(f"{r.sampler}/{name}: rank ECDF leaves the simultaneous "
                               f"{100 * (1 - alpha_ecdf):.1f} % band")
            for lv in levels:
                # coverage of the central rank interval [a, L - a]: under calibration exactly
                # (L - 2a + 1) / (L + 1), so finite n_post biases nothing
                a = int(np.floor(0.5 * (1 - lv) * (r.n_post + 1)))
                nominal = (r.n_post - 2 * a + 1) / (r.n_post + 1)
                k = int(np.sum((r.ranks[:, j] >= a) & (r.ranks[:, j] <= r.n_post - a)))
                lo, hi = clopper_pearson(k, r.n_draws, a_cov)
                tag = f"{int(round(100 * lv))}"
                row[f"coverage_{tag}"] = k / r.n_draws
                row[f"nominal_{tag}"] = nominal
                row[f"ci_{tag}"] = [float(lo), float(hi)]
                if not lo <= nominal <= hi:
                    flagged.append(f"{r.sampler}/{name}: {tag} % coverage {k / r.n_draws:.3f} "
                                   f"(exact interval {lo:.3f}-{hi:.3f}) excludes the nominal "
                                   f"{nominal:.3f}")
            rows.append(row)
    return {"verdict": "fail" if flagged else "pass", "flagged": flagged, "rows": rows,
            "alpha_ecdf": alpha_ecdf, "alpha_coverage": alpha_coverage}


def write_sbc(results: Sequence[SbcResult], outdir: str | os.PathLike[str],
              note: str = "") -> dict[str, Path]:
    """Write ``sbc.json``, ``sbc.csv``, ``sbc.md`` and the figures for each sampler.

    Parameters
    ----------
    results : sequence of SbcResult
    outdir : path
    note : str
        Caveat written into the Markdown table.

    Returns
    -------
    dict of str -> pathlib.Path
    """
    from eorinfer.report.pipeline_plots import plot_coverage, plot_rank_histograms

    out = Path(outdir)
    rows = [row for r in results for row in r.table()]
    verdict = sbc_verdict(results)
    files: dict[str, Path] = {}
    body = {"rows": rows, "note": note, "verdict": verdict,
            "n_skipped": {r.sampler: r.n_skipped for r in results},
            "ranks": {r.sampler: {"param_names": list(r.param_names), "n_post": r.n_post,
                                  "ranks": r.ranks.tolist(), "wall_s": r.wall_s}
                      for r in results}}
    files["json"] = atomic_write_text(out / "sbc.json", json.dumps(body, indent=1) + "\n")
    cols = list(rows[0]) if rows else []
    csv = [",".join(cols)] + [",".join(str(row[c]) for c in cols) for row in rows]
    files["csv"] = atomic_write_text(out / "sbc.csv", "\n".join(csv) + "\n")
    md = [f"SBC verdict: {verdict['verdict'].upper()}"
          + (": " + "; ".join(verdict["flagged"]) if verdict["flagged"] else
             " (simultaneous ECDF bands and exact binomial coverage intervals, Bonferroni-"
             "corrected)"),
          "", "| sampler | parameter | draws | cov 68 % | cov 95 % | rank p |",
          "|---|---|---|---|---|---|"]
    for row in rows:
        md.append(f"| {row['sampler']} | {row['parameter']} | {row['n_draws']} | "
                  f"{row.get('coverage_68', float('nan')):.3f} +- {row.get('err_68', 0):.3f} | "
                  f"{row.get('coverage_95', float('nan')):.3f} +- {row.get('err_95', 0):.3f} | "
                  f"{row['rank_uniform_p']:.3f} |")
    md += ["", "The coverages in this table are those of the draws' sample-quantile intervals, "
           "whose expected value for L draws is below nominal even when calibrated (95 % of 100 "
           "draws: 0.931); the verdict uses the central rank intervals, whose probability is "
           "exact, and their Clopper-Pearson intervals (sbc.json, verdict.rows)."]
    md += ["", "Skipped fits (not converged, or too few near-independent draws): "
           + ", ".join(f"{r.sampler} {r.n_skipped}" for r in results)]
    if note:
        md += ["", note]
    files["md"] = atomic_write_text(out / "sbc.md", "\n".join(md) + "\n")
    for r in results:
        files[f"ranks_{r.sampler}"] = plot_rank_histograms(
            {n: r.ranks[:, j] for j, n in enumerate(r.param_names)}, r.n_post,
            out / f"sbc_ranks_{r.sampler}.png", title=f"SBC ranks, {r.sampler}, {r.n_draws} draws")
        levels = sorted(r.hits)
        files[f"coverage_{r.sampler}"] = plot_coverage(
            levels, {n: [r.coverage(lv)[j] for lv in levels] for j, n in enumerate(r.param_names)},
            {n: [r.coverage_error(lv) for lv in levels] for n in r.param_names},
            out / f"sbc_coverage_{r.sampler}.png", title=f"coverage, {r.sampler}")
    return files


# --------------------------------------------------------------------------- from a config


def _sampler_for(name: str, sbc: Any) -> Any:
    if name == "emcee":
        from eorinfer.samplers.emcee import EmceeSampler

        return EmceeSampler(walkers=sbc.walkers, steps=sbc.steps, burn=sbc.burn,
                            ensembles=sbc.ensembles, check_every=sbc.check_every,
                            ess_min=float(sbc.n_post))
    from eorinfer.samplers.dynesty import DynestySampler

    return DynestySampler(nlive=sbc.nlive, dlogz=sbc.dlogz, sample=sbc.dynesty_sample,
                          ess_min=float(sbc.n_post))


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


def sbc_problem(cfg: Any) -> SbcProblem:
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


def sbc_from_config(cfg: Any, outdir: str | os.PathLike[str] | None = None, *,
                    progress: bool = True) -> dict[str, Any]:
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
        ``[sbc]`` holds the number of draws, the seed and the small sampler settings.
    outdir : path, optional
        Default ``chains/<name>/sbc``.
    progress : bool
        Log one line per draw on stderr.

    Returns
    -------
    dict
        ``outdir``, ``rows`` (the table), ``files``.
    """
    import sys

    out = Path(outdir) if outdir is not None else Path("chains") / cfg.name / "sbc"
    out.mkdir(parents=True, exist_ok=True)
    prob = sbc_problem(cfg)
    draw_prior, simulate_draw, names = prob.draw_prior, prob.simulate, prob.param_names

    results = []
    for name in cfg.sbc.samplers:
        sampler = _sampler_for(name, cfg.sbc)

        def posterior(problem: Any, rng: np.random.Generator, sampler: Any = sampler) -> Any:
            res = sampler.run(problem.likelihood, problem.priors,
                              seed=int(rng.integers(0, 2**31 - 1)))
            draws, _ = independent_draws(res, cfg.sbc.n_post, rng)
            return draws, bool(res.meta.get("converged", False))

        def tick(i: int, n: int, name: str = name) -> None:
            if progress:
                print(f"sbc {name}: draw {i}/{n}", file=sys.stderr, flush=True)

        results.append(run_sbc(draw_prior, simulate_draw, posterior, cfg.sbc.n, cfg.sbc.seed,
                               param_names=names, n_post=cfg.sbc.n_post, sampler=name,
                               progress=tick))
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
    note = (fg_note + "; 21 cm parameters drawn from their priors; fresh radiometer noise "
            "per draw. Only converged fits with n_post near-independent draws are ranked. "
            "Coverage errors are binomial, sqrt(l (1 - l) / n); the verdict uses exact "
            "Clopper-Pearson intervals and simultaneous ECDF bands, Bonferroni-corrected.")
    files = write_sbc(results, out, note=note)
    return {"outdir": str(out), "rows": [r for res in results for r in res.table()],
            "verdict": sbc_verdict(results),
            "n_skipped": {r.sampler: r.n_skipped for r in results},
            "files": {k: str(v) for k, v in files.items()}}
