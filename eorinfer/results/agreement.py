"""Sampler agreement: do two posteriors of the same problem agree, in their own MC errors.

For each parameter the two runs (a, b) are compared by five statistics, each in units of its
Monte Carlo error computed from the effective sample sizes E_a, E_b (bulk ESS for moments,
tail ESS for quantiles; Kish ESS for weighted nested samples):

- **mean**: z = (m_a - m_b) / sqrt(s_a^2 / E_a + s_b^2 / E_b);
- **sd**: z = ln(s_a / s_b) / sqrt(r_a^2 + r_b^2), with r = sqrt((kappa - 1) / (4 E)) the
  relative error of an sd estimate (kappa = m4 / m2^2, 3 for a Gaussian, where r = 1/sqrt(2E);
  for equal ESS the tolerance is then the issue's 1 +- 3/sqrt(ESS) at z = 3);
- **5 % and 95 % quantiles**: z = (q_a - q_b) / sqrt(e_a^2 + e_b^2), e = (Q(p + d) - Q(p - d)) / 2
  with d = sqrt(p (1 - p) / E) (the binomial MC error of a quantile, transformed by the
  sample's own inverse CDF);
- **two-sample ECDF distance**: the Kolmogorov distance D between the (weighted) ECDFs,
  judged against the Kolmogorov distribution with the effective size E_a E_b / (E_a + E_b),
  not the raw number of (autocorrelated, or duplicated) draws.

A statistic fails when its two-sided p-value is below alpha / m (Bonferroni over the m = 5 x
n_param tests of a pair; the family-wise alpha defaults to 0.01). The verdict is ``"pass"``
when no statistic fails, else ``"fail"`` with the failing parameters listed. On failure
:func:`better_of` says which run's own diagnostics are better.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

from eorinfer.products.result import Result
from eorinfer.results.convergence import verdict_of

ALPHA = 0.01
N_STATS = 5
QUANTILES = (0.05, 0.95)


def weighted_quantile(x: np.ndarray, w: np.ndarray, p: np.ndarray | float) -> np.ndarray:
    """Quantile(s) ``p`` of samples ``x`` (n,) with weights ``w`` (n,) (mid-point ECDF)."""
    order = np.argsort(x, kind="stable")
    xs, ws = np.asarray(x, float)[order], np.asarray(w, float)[order]
    cdf = (np.cumsum(ws) - 0.5 * ws) / np.sum(ws)
    return np.interp(p, cdf, xs)


def quantile_mcse(x: np.ndarray, w: np.ndarray, p: float, ess: float) -> tuple[float, float]:
    """(quantile, its MC standard error) at probability ``p`` for effective size ``ess``."""
    d = np.sqrt(p * (1 - p) / max(ess, 1.0))
    lo, q, hi = weighted_quantile(x, w, np.clip([p - d, p, p + d], 0.0, 1.0))
    return float(q), float(0.5 * (hi - lo))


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
    """(bulk, tail) ESS per parameter from the stored verdict (Kish ESS for weighted runs)."""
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


def _kappa(x: np.ndarray, w: np.ndarray) -> float:
    m = np.sum(w * x) / np.sum(w)
    m2 = np.sum(w * (x - m) ** 2) / np.sum(w)
    m4 = np.sum(w * (x - m) ** 4) / np.sum(w)
    return float(m4 / m2**2) if m2 > 0 else 3.0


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
    if tuple(a.param_names) != tuple(b.param_names):
        raise ValueError(f"different parameters: {a.param_names} vs {b.param_names}")
    n_tests = N_STATS * max(len(a.param_names), 1)
    a_each = alpha / n_tests
    z_crit = float(stats.norm.isf(a_each / 2))
    ea, eb = effective_sizes(a), effective_sizes(b)
    per: dict[str, Any] = {}
    failing = []
    for j, name in enumerate(a.param_names):
        xa, xb = a.samples[:, j], b.samples[:, j]
        wa, wb = a.weights, b.weights
        (ba, ta), (bb, tb) = ea[name], eb[name]
        ma, mb = float(np.sum(wa * xa)), float(np.sum(wb * xb))
        sa, sb = float(np.sqrt(np.sum(wa * (xa - ma) ** 2))), float(np.sqrt(np.sum(wb * (xb - mb)
                                                                                   ** 2)))
        se_m = np.sqrt(sa**2 / max(ba, 1) + sb**2 / max(bb, 1))
        z_mean = (ma - mb) / se_m if se_m > 0 else 0.0
        ra = np.sqrt(max(_kappa(xa, wa) - 1, 0.5) / (4 * max(ba, 1)))
        rb = np.sqrt(max(_kappa(xb, wb) - 1, 0.5) / (4 * max(bb, 1)))
        z_sd = float(np.log(sa / sb) / np.hypot(ra, rb)) if sa > 0 and sb > 0 else 0.0
        entry: dict[str, Any] = {
            "mean_a": ma, "mean_b": mb, "mcse_mean_a": sa / np.sqrt(max(ba, 1)),
            "mcse_mean_b": sb / np.sqrt(max(bb, 1)), "z_mean": float(z_mean),
            "sd_a": sa, "sd_b": sb, "sd_ratio": sa / sb if sb > 0 else float("nan"),
            "sd_ratio_tolerance": float(np.expm1(z_crit * np.hypot(ra, rb))), "z_sd": z_sd,
            "ess_a": ba, "ess_b": bb}
        zs = [abs(z_mean), abs(z_sd)]
        for p in QUANTILES:
            qa, ua = quantile_mcse(xa, wa, p, ta)
            qb, ub = quantile_mcse(xb, wb, p, tb)
            z = (qa - qb) / np.hypot(ua, ub) if np.hypot(ua, ub) > 0 else 0.0
            key = f"q{int(round(100 * p)):02d}"
            entry.update({f"{key}_a": qa, f"{key}_b": qb, f"{key}_mcse_a": ua,
                          f"{key}_mcse_b": ub, f"z_{key}": float(z)})
            zs.append(abs(z))
        d = ecdf_distance(xa, wa, xb, wb)
        n_eff = min(ba, ta) * min(bb, tb) / max(min(ba, ta) + min(bb, tb), 1e-12)
        p_ks = float(stats.kstwobign.sf(np.sqrt(n_eff) * d))
        entry.update({"ecdf_distance": d, "ecdf_n_eff": float(n_eff), "ecdf_pvalue": p_ks})
        failed = [k for k, z in zip(("mean", "sd", "q05", "q95"), zs, strict=True) if z > z_crit]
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


def better_of(results: Sequence[Result]) -> tuple[str, str]:
    """(name, reason) of the run whose own diagnostics are better.

    A converged run beats an unconverged one; between equals, the larger smallest ESS wins.
    """
    def score(r: Result) -> tuple[int, float]:
        v = verdict_of(r.meta)
        ess = min((min(e) for e in effective_sizes(r).values()), default=0.0)
        return int(bool(v.get("converged"))), ess

    ranked = sorted(results, key=score, reverse=True)
    best = ranked[0]
    c, e = score(best)
    words = "converged" if c else "not converged either"
    return best.sampler, (f"{best.sampler} has the better diagnostics ({words}, smallest ESS "
                          f"{e:.0f} against {score(ranked[1])[1]:.0f} for {ranked[1].sampler})")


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
