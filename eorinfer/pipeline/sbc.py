"""Simulation-based calibration (Talts et al. 2018) of the inference.

The kernel is model-agnostic: :func:`run_sbc` draws theta from the prior, simulates data,
obtains posterior draws and records, per parameter, the rank of the true value among the
draws and whether the central 68 % / 95 % credible intervals contain it. For a calibrated
inference the ranks are uniform on 0..n_post and each interval covers the truth with its
nominal probability; over ``n`` independent draws the coverage is binomial, with standard
error sqrt(l (1 - l) / n) about the nominal level l.

:func:`sbc_from_config` plugs the package's own pieces into that kernel: the prior set and
likelihood of :mod:`eorinfer.inference`, the simulated sky spectrum as the foreground, the
configured 21 cm model, radiometer noise, and both samplers. The foreground spectrum is held
fixed across draws (it is the simulated sky, not a prior draw); with the foreground
coefficients marginalised (or sampled under wide priors) the 21 cm marginal posterior does
not depend on where the foreground sits, so the calibration of the 21 cm parameters is still
tested; this is stated in the outputs.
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

LEVELS = (0.68, 0.95)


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
    """

    sampler: str
    param_names: tuple[str, ...]
    ranks: np.ndarray
    n_post: int
    hits: dict[float, np.ndarray]
    truths: FloatArray
    wall_s: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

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
    for i in range(n):
        sim_rng = np.random.default_rng(seeds[i, 0])
        theta = np.asarray(draw_prior(sim_rng), float)
        data = simulate(theta, sim_rng)
        draws = np.asarray(posterior(data, np.random.default_rng(seeds[i, 1])), float)
        if draws.ndim != 2 or draws.shape[1] != len(names):
            raise InputError(f"posterior returned draws of shape {draws.shape}, expected "
                             f"(m, {len(names)})")
        if draws.shape[0] > n_post:
            idx = np.linspace(0, draws.shape[0] - 1, n_post).round().astype(int)
            draws = draws[idx]
        ranks.append(ranks_of(theta, draws))
        truths.append(theta)
        for lv in hits:
            hits[lv].append(covered(theta, draws, lv))
        if progress is not None:
            progress(i + 1, n)
    return SbcResult(sampler=sampler, param_names=names, ranks=np.array(ranks),
                     n_post=int(min(n_post, draws.shape[0])),
                     hits={lv: np.array(h) for lv, h in hits.items()},
                     truths=np.array(truths), wall_s=time.perf_counter() - t0)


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
    files: dict[str, Path] = {}
    body = {"rows": rows, "note": note,
            "ranks": {r.sampler: {"param_names": list(r.param_names), "n_post": r.n_post,
                                  "ranks": r.ranks.tolist(), "wall_s": r.wall_s}
                      for r in results}}
    files["json"] = atomic_write_text(out / "sbc.json", json.dumps(body, indent=1) + "\n")
    cols = list(rows[0]) if rows else []
    csv = [",".join(cols)] + [",".join(str(row[c]) for c in cols) for row in rows]
    files["csv"] = atomic_write_text(out / "sbc.csv", "\n".join(csv) + "\n")
    md = ["| sampler | parameter | draws | cov 68 % | cov 95 % | rank p |",
          "|---|---|---|---|---|---|"]
    for row in rows:
        md.append(f"| {row['sampler']} | {row['parameter']} | {row['n_draws']} | "
                  f"{row.get('coverage_68', float('nan')):.3f} +- {row.get('err_68', 0):.3f} | "
                  f"{row.get('coverage_95', float('nan')):.3f} +- {row.get('err_95', 0):.3f} | "
                  f"{row['rank_uniform_p']:.3f} |")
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

        return EmceeSampler(walkers=sbc.walkers, steps=sbc.steps, burn=sbc.burn)
    from eorinfer.samplers.dynesty import DynestySampler

    return DynestySampler(nlive=sbc.nlive, dlogz=sbc.dlogz, sample=sbc.dynesty_sample)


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
    priors = build_problem(cfg, base).priors

    def draw_prior(rng: np.random.Generator) -> FloatArray:
        return priors.sample(1, rng)[0]

    def simulate_draw(theta: FloatArray, rng: np.random.Generator) -> Any:
        full = priors.full(theta)
        params = dict(zip(priors.names, (float(v) for v in full), strict=True))
        c = dataclasses.replace(
            cfg, signal=dataclasses.replace(cfg.signal, params=params),
            noise=dataclasses.replace(cfg.noise, inject=True,
                                      seed=int(rng.integers(0, 2**31 - 1))))
        return build_problem(c, mock_data(c, sky_k=sky, freq_mhz=freq))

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
            return res.equal_weight(rng)

        def tick(i: int, n: int, name: str = name) -> None:
            if progress:
                print(f"sbc {name}: draw {i}/{n}", file=sys.stderr, flush=True)

        results.append(run_sbc(draw_prior, simulate_draw, posterior, cfg.sbc.n, cfg.sbc.seed,
                               param_names=names, n_post=cfg.sbc.n_post, sampler=name,
                               progress=tick))
    note = ("Foreground: the simulated sky spectrum projected onto the foreground model "
            f"({cfg.foreground.model}, degree {cfg.foreground.degree}), held fixed across "
            "draws; 21 cm parameters drawn from their priors; fresh radiometer noise per "
            "draw. Coverage errors are binomial, sqrt(l (1 - l) / n).")
    files = write_sbc(results, out, note=note)
    return {"outdir": str(out), "rows": [r for res in results for r in res.table()],
            "files": {k: str(v) for k, v in files.items()}}
