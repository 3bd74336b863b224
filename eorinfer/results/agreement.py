"""Sampler agreement: do two posteriors of the same problem agree, in their own MC errors.

For each parameter the two runs (a, b) are compared by five statistics, each in units of its
Monte Carlo error. The errors are each run's own (``meta["mcse"]``, :mod:`eorinfer.results.mcse`:
replicate runs for nested sampling, the delta method for importance sampling); where a run
stores none (MCMC), they follow from its bulk ESS (moments) and tail ESS (quantiles):

- **mean**: z = (m_a - m_b) / sqrt(e_a^2 + e_b^2), with e = s / sqrt(E) from an ESS E;
- **sd**: z = ln(s_a / s_b) / sqrt(r_a^2 + r_b^2), with r = e_sd / s the relative error of the
  sd (from an ESS, r = sqrt((kappa - 1) / (4 E)), kappa = m4 / m2^2: 3 for a Gaussian, where
  r = 1/sqrt(2E); for equal ESS the tolerance is then the issue's 1 +- 3/sqrt(ESS) at z = 3);
- **5 % and 95 % quantiles**: z = (q_a - q_b) / sqrt(e_a^2 + e_b^2); from an ESS,
  e = (Q(p + d) - Q(p - d)) / 2 with d = sqrt(p (1 - p) / E) (the binomial MC error of a
  quantile, transformed by the sample's own inverse CDF);
- **two-sample ECDF distance**: the Kolmogorov distance D between the (weighted) ECDFs,
  judged against the Kolmogorov distribution with the effective size E_a E_b / (E_a + E_b)
  (each run's smallest per-parameter ESS, equivalent to its MC errors), not the raw number of
  (autocorrelated, or duplicated) draws.

A statistic fails when its two-sided p-value is below alpha / m (Bonferroni over the m = 5 x
n_param tests of a pair; the family-wise alpha defaults to 0.01). The verdict is ``"pass"``
when no statistic fails, else ``"fail"`` with the failing parameters listed. On failure
:func:`better_of` says which run's own diagnostics are better (converged first, then the
larger worst-parameter ESS over the required ESS).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from eorinfer.products.result import Result
from eorinfer.results.convergence import verdict_of
from eorinfer.results.mcse import (
    QUANTILES,
    STATISTICS,
    ess_mcse,
    mcmc_mcse,
    point_statistics,
    quantile_mcse,
    weighted_quantile,
)

__all__ = ["agreement", "better_of", "compare_pair", "ecdf_distance", "effective_sizes",
           "errors_of", "ess_ratio", "one_line", "quantile_mcse", "weighted_quantile"]

ALPHA = 0.01
N_STATS = 5


def ecdf_distance(xa: np.ndarray, wa: np.ndarray, xb: np.ndarray, wb: np.ndarray) -> float:
    """Largest difference of the two weighted ECDFs."""
    grid = np.sort(np.concatenate([xa, xb]))

    def ecdf(x: np.ndarray, w: np.ndarray) -> np.ndarray:
        order = np.argsort(x, kind="stable")
        c = np.cumsum(np.asarray(w, float)[order]) / np.sum(w)
        idx = np.searchsorted(np.asarray(x)[order], grid, side="right")
        return np.where(idx > 0, c[np.maximum(idx - 1, 0)], 0.0)
    return float(np.max(np.abs(ecdf(xa, wa) - ecdf(xb, wb))))


def effective_sizes(result: Result) -> dict[str, tuple[float, float]]:
    """(bulk, tail) ESS per parameter from the stored verdict.

    For weighted runs they are the sizes equivalent to the run's MC errors; the Kish ESS only
    for an old result whose verdict has no per-parameter entry.
    """
    per = verdict_of(result.meta).get("per_parameter", {})
    out = {}
    for j, name in enumerate(result.param_names):
        d = per.get(name)
        if d is not None:
            out[name] = (float(d["ess_bulk"]), float(d["ess_tail"]))
        elif result.is_weighted:
            out[name] = (result.ess(), result.ess())
        else:
            tau = result.meta.get("tau") or [1.0] * len(result.param_names)
            n = result.samples.shape[0] / max(float(tau[j]), 1.0)
            out[name] = (n, n)
    return out


def errors_of(result: Result) -> dict[str, dict[str, float]]:
    """Each parameter's MC errors of :data:`~eorinfer.results.mcse.STATISTICS`.

    The run's own (``meta["mcse"]``: nested sampling, importance sampling) where it stores
    them; for an unweighted (MCMC) run :func:`eorinfer.results.mcse.mcmc_mcse` (its bulk and
    tail ESS, or the spread of its half-ensembles where larger); else the ESS formulas.
    """
    stored = result.meta.get("mcse") or {}
    sizes = effective_sizes(result)
    n_ens = int(result.meta.get("ensembles") or 1)
    n_walk = int(result.meta.get("walkers") or 1)
    out = {}
    for j, name in enumerate(result.param_names):
        if name in stored:
            out[name] = {k: float(stored[name][k]) for k in STATISTICS}
        elif not result.is_weighted:
            out[name] = mcmc_mcse(result.samples[:, j], *sizes[name], n_ens, n_walk)
        else:
            out[name] = ess_mcse(result.samples[:, j], result.weights, *sizes[name])
    return out


def _ecdf_size(result: Result, bulk: float, tail: float) -> float:
    """The effective size behind a run's ECDF: its smaller ESS (and at most its Kish ESS)."""
    size = min(bulk, tail)
    return min(size, result.ess()) if result.is_weighted else size


def _z(diff: float, err: float) -> float:
    return float(diff / err) if err > 0 else 0.0


def compare_pair(a: Result, b: Result, alpha: float = ALPHA) -> dict[str, Any]:
    """The agreement verdict of two runs on the same parameters (see the module docstring).

    Parameters
    ----------
    a, b : Result
    alpha : float
        Family-wise false-alarm probability of the pair.

    Returns
    -------
    dict
        ``verdict`` ("pass" / "fail"), ``failing`` (parameter names), ``samplers``,
        ``alpha``, ``z_crit``, ``per_parameter`` (name -> statistics and ``pass``).
    """
    from scipy import stats  # here, not at import: a one-sampler fit never loads scipy.stats

    if tuple(a.param_names) != tuple(b.param_names):
        raise ValueError(f"different parameters: {a.param_names} vs {b.param_names}")
    n_tests = N_STATS * max(len(a.param_names), 1)
    a_each = alpha / n_tests
    z_crit = float(stats.norm.isf(a_each / 2))
    ea, eb = effective_sizes(a), effective_sizes(b)
    erra, errb = errors_of(a), errors_of(b)
    per: dict[str, Any] = {}
    failing = []
    for j, name in enumerate(a.param_names):
        xa, xb = a.samples[:, j], b.samples[:, j]
        wa, wb = a.weights, b.weights
        (ba, ta), (bb, tb) = ea[name], eb[name]
        sta, stb = point_statistics(xa, wa), point_statistics(xb, wb)
        ua, ub = erra[name], errb[name]
        ma, mb, sa, sb = sta["mean"], stb["mean"], sta["sd"], stb["sd"]
        z_mean = _z(ma - mb, float(np.hypot(ua["mean"], ub["mean"])))
        ra = ua["sd"] / sa if sa > 0 else 0.0
        rb = ub["sd"] / sb if sb > 0 else 0.0
        z_sd = _z(float(np.log(sa / sb)), float(np.hypot(ra, rb))) if sa > 0 and sb > 0 else 0.0
        entry: dict[str, Any] = {
            "mean_a": ma, "mean_b": mb, "mcse_mean_a": ua["mean"], "mcse_mean_b": ub["mean"],
            "z_mean": z_mean, "sd_a": sa, "sd_b": sb,
            "sd_ratio": sa / sb if sb > 0 else float("nan"),
            "sd_ratio_tolerance": float(np.expm1(z_crit * np.hypot(ra, rb))), "z_sd": z_sd,
            "mcse_sd_a": ua["sd"], "mcse_sd_b": ub["sd"], "ess_a": ba, "ess_b": bb}
        zs = [abs(z_mean), abs(z_sd)]
        for key in QUANTILES:
            z = _z(sta[key] - stb[key], float(np.hypot(ua[key], ub[key])))
            entry.update({f"{key}_a": sta[key], f"{key}_b": stb[key], f"{key}_mcse_a": ua[key],
                          f"{key}_mcse_b": ub[key], f"z_{key}": z})
            zs.append(abs(z))
        d = ecdf_distance(xa, wa, xb, wb)
        na, nb = _ecdf_size(a, ba, ta), _ecdf_size(b, bb, tb)
        n_eff = na * nb / max(na + nb, 1e-12)
        p_ks = float(stats.kstwobign.sf(np.sqrt(n_eff) * d))
        entry.update({"ecdf_distance": d, "ecdf_n_eff": float(n_eff), "ecdf_pvalue": p_ks})
        failed = [k for k, z in zip(STATISTICS, zs, strict=True) if z > z_crit]
        if p_ks < a_each:
            failed.append("ecdf")
        entry["failed"] = failed
        entry["pass"] = not failed
        per[name] = entry
        if failed:
            failing.append(name)
    return {"verdict": "fail" if failing else "pass", "failing": failing,
            "samplers": [a.sampler, b.sampler], "alpha": alpha, "z_crit": z_crit,
            "per_parameter": per}


def ess_ratio(result: Result) -> tuple[float, float, str]:
    """(ratio, ESS, parameter) of a run's worst parameter: its ESS over the required ESS.

    The ESS of a parameter is the smallest size known for it: bulk and tail ESS, the sizes
    equivalent to its MC errors (``ess_bulk_mc``, ``ess_tail_mc``, MCMC) and, for a weighted
    run, never more than its Kish ESS (a run of 5 distinct weighted draws carries at most 5
    draws' information, whatever its replicate errors say). The required ESS is the verdict's
    ``criteria["ess_min"]`` (default :data:`~eorinfer.results.convergence.ESS_MIN`). A run
    without per-parameter diagnostics has ratio 0.
    """
    from eorinfer.results.convergence import ESS_MIN

    v = verdict_of(result.meta)
    need = float((v.get("criteria") or {}).get("ess_min") or ESS_MIN)
    per = v.get("per_parameter") or {}
    kish = result.ess() if result.is_weighted else np.inf
    keys = ("ess_bulk", "ess_tail", "ess_bulk_mc", "ess_tail_mc")
    worst, name = np.inf, ""
    for n in result.param_names:
        d = per.get(n)
        e = 0.0 if d is None else min([float(d[k]) for k in keys if d.get(k) is not None]
                                      + [kish])
        e = e if np.isfinite(e) else 0.0
        if e < worst:
            worst, name = e, n
    worst = worst if np.isfinite(worst) else 0.0
    return worst / need, worst, name


def better_of(results: Sequence[Result]) -> tuple[str, str]:
    """(name, reason) of the run whose own diagnostics are better.

    The rule is lexicographic and monotone in each run's own diagnostics:

    1. a converged run beats an unconverged one;
    2. then the larger worst-parameter ESS ratio (:func:`ess_ratio`: the smallest ESS over
       the parameters, capped by the Kish ESS of a weighted run, over the required ESS);
    3. then fewer failed criteria, then fewer imprecise parameters.

    Raising a run's ESS (all else equal) can only move it up. Counting failed criteria first
    (the earlier rule) did not: every parameter's ESS is its own criterion, so a dynesty run
    collapsed onto 5 weighted draws (one failed criterion, Kish ESS 5) ranked above an emcee
    run with ESS 207 in each of several parameters.
    """
    def score(r: Result) -> tuple[int, float, int, int]:
        v = verdict_of(r.meta)
        return (int(bool(v.get("converged"))), ess_ratio(r)[0],
                -len(v.get("reasons") or []), -len(v.get("precision") or []))

    best, other = sorted(results, key=score, reverse=True)[:2]
    cb, co = score(best)[0], score(other)[0]
    (rb, eb, nb), (ro, eo, no) = ess_ratio(best), ess_ratio(other)
    words = (f"converged, {other.sampler} not" if cb and not co else
             "both converged" if cb else "neither converged")
    return best.sampler, (
        f"{best.sampler} has the better diagnostics ({words}; worst-parameter ESS {eb:.0f} "
        f"({nb}) = {rb:.2f} of the required, against {eo:.0f} ({no}) = {ro:.2f} for "
        f"{other.sampler})")


def agreement(results: Sequence[Result], alpha: float = ALPHA) -> dict[str, Any]:
    """The agreement verdict of the first two runs, with the better run named on failure.

    Parameters
    ----------
    results : sequence of Result
        Two or more runs on the same parameters.
    alpha : float
        Family-wise false-alarm probability.

    Returns
    -------
    dict
        :func:`compare_pair`'s dict plus ``better`` and ``better_reason`` when it fails.
    """
    if len(results) < 2:
        raise ValueError("agreement needs at least two results")
    out = compare_pair(results[0], results[1], alpha)
    if out["verdict"] == "fail":
        out["better"], out["better_reason"] = better_of(results[:2])
    return out


def one_line(verdict: dict[str, Any]) -> str:
    """e.g. ``agreement emcee vs dynesty: FAIL on dzT (sd, q95); dynesty has the better ...``."""
    a, b = verdict["samplers"]
    if verdict["verdict"] == "pass":
        return f"agreement {a} vs {b}: pass (every parameter within its MC errors)"
    parts = [f"{n} ({', '.join(verdict['per_parameter'][n]['failed'])})"
             for n in verdict["failing"]]
    tail = f"; {verdict['better_reason']}" if verdict.get("better_reason") else ""
    return f"agreement {a} vs {b}: FAIL on " + "; ".join(parts) + tail
