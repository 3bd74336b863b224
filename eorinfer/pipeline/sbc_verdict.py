"""The SBC verdict: simultaneous ECDF bands and exact binomial coverage intervals.

:func:`sbc_verdict` fails a set of :class:`~eorinfer.pipeline.sbc_ranks.SbcResult` if any
rank ECDF leaves its simultaneous band (Saeilynoja, Buerkner & Vehtari 2022, the simulation
method: :func:`ecdf_band_gamma`) or any nominal level lies outside the Clopper-Pearson
interval of its coverage (:func:`clopper_pearson`), Bonferroni-corrected over levels,
parameters and samplers. With the defaults ``ALPHA_ECDF = ALPHA_COVERAGE = 0.025`` a
calibrated inference is flagged at most 5 % of the time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from eorinfer.pipeline.sbc_ranks import SbcResult, min_tail_probs

ALPHA_ECDF = 0.025
ALPHA_COVERAGE = 0.025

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
        _GAMMA_CACHE[key] = float(np.quantile(min_tail_probs(sims, n_post), alpha))
    return _GAMMA_CACHE[key]


def clopper_pearson(k: int, n: int, alpha: float) -> tuple[float, float]:
    """Exact (Clopper-Pearson) 1 - alpha interval of a binomial proportion k / n."""
    from scipy import stats

    lo = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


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
        p_min = r.ecdfmin_tail_prob()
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
