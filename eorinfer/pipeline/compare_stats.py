"""The models of a comparison and the statistics of their evidences.

:class:`ModelSpec` (one row of the grid) and :class:`EvidenceRun` (one sampler run of it),
the scans around the reference model, and the table: seed-mean ln Z and its error, ln B
against the reference, Jeffreys' verdict, BIC / AIC, the prior-width sensitivity and the
width-independent stable degree. Pure functions of the runs (no configuration, no sampler);
:mod:`eorinfer.pipeline.compare` runs the grid and re-exports these names.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer.errors import ConfigError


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
    regions : int
        Number N of index regions of a ``"regions"`` foreground row (0: not such a row).
    """

    label: str
    signal_model: str
    degree: int
    scan: str = ""
    foreground: str = ""
    regions: int = 0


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
        top = max(rs, key=lambda r: r.logz)
        ln_b = float(mean_z - ref_z)
        err_b = 0.0 if spec.label == reference else float(np.hypot(err_z, ref_err))
        row = {"model": spec.label, "signal_model": spec.signal_model,
               "degree": spec.degree, "regions": spec.regions or None, "scan": spec.scan,
               "n_seeds": int(z.size),
               "logz_mean": float(z.mean()), "logz_scatter": scatter,
               "logzerr_mean": float(zerr.mean()),
               "logz_err": float(err_z),
               "ln_bayes_vs_reference": ln_b, "ln_bayes_err": err_b,
               "verdict": "reference" if spec.label == reference else jeffreys(ln_b),
               "few_seeds": bool(z.size < 3 or len(ref) < 3),
               "max_logl": float(max_logl), "k": rs[0].n_params, "BIC": float(bic),
               "AIC": float(aic), "dBIC_vs_reference": float(bic - ref_bic[0]),
               "dAIC_vs_reference": float(aic - ref_bic[1]),
               "wall_s": float(sum(r.wall_s for r in runs if r.label == spec.label)),
               "residual_rms_mk": float(min(r.rms_mk for r in rs)),
               # the posterior of the seed with the largest ln Z (a run that missed the main
               # mode has a lower one); None with nothing sampled
               "posterior_mean": top.signal_mean, "posterior_sd": top.signal_sd}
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


def regions_scan(rows: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The scan over the number N of index regions: ln B of each N against the best N.

    The scan is the rows of ``scan`` ``"regions"`` and the reference row when it has N too
    (``regions`` set), all with the reference's 21 cm model. Each gets ``ln_bayes_vs_best``
    (seed-mean ln Z minus the largest of the scan, <= 0) and its error (the two rows' errors
    in quadrature; 0 for the best row), in place.

    Parameters
    ----------
    rows : sequence of dict
        From :func:`compare_table` (the reference first).

    Returns
    -------
    dict or None
        ``preferred_regions`` (N of the largest ln Z), ``rows`` (one per N, ascending:
        ``regions``, ``model``, ``logz_mean``, ``logz_err``, ``ln_bayes_vs_best``,
        ``ln_bayes_vs_best_err``, ``verdict`` against the best, ``few_seeds``,
        ``prior_sensitive``, ``signal_mean`` and ``signal_sd``: the 21 cm parameters'
        posterior from the seed of the largest ln Z), ``within_error`` (the other N whose ln B
        against the best is within 2 errors of 0: the preference over them is not resolved);
        None without such rows.
    """
    if not rows:
        return None
    model = rows[0]["signal_model"]
    scan = sorted((r for r in rows if r.get("regions") and r["signal_model"] == model
                   and r["scan"] in ("reference", "regions")), key=lambda r: r["regions"])
    if len(scan) < 2:
        return None
    errs = [float(r["logz_err"]) for r in scan]
    best = int(np.argmax([r["logz_mean"] for r in scan]))
    out = []
    for r, err in zip(scan, errs, strict=True):
        ln_b = float(r["logz_mean"] - scan[best]["logz_mean"])
        r["ln_bayes_vs_best"] = ln_b
        r["ln_bayes_vs_best_err"] = 0.0 if r is scan[best] else float(np.hypot(err,
                                                                               errs[best]))
        sig = {k: v for k, v in (r.get("posterior_mean") or {}).items() if not _fg_name(k)}
        out.append({"regions": int(r["regions"]), "model": r["model"],
                    "logz_mean": float(r["logz_mean"]), "logz_err": err,
                    "ln_bayes_vs_best": ln_b, "ln_bayes_vs_best_err":
                    r["ln_bayes_vs_best_err"], "verdict": "best" if r is scan[best]
                    else jeffreys(ln_b), "few_seeds": bool(r["few_seeds"]),
                    "prior_sensitive": r.get("prior_sensitive"),
                    "signal_mean": sig, "signal_sd": {
                        k: (r.get("posterior_sd") or {})[k] for k in sig}})
    close = [r["regions"] for r in out if r["verdict"] != "best"
             and abs(r["ln_bayes_vs_best"]) < 2.0 * r["ln_bayes_vs_best_err"]]
    return {"preferred_regions": int(scan[best]["regions"]), "within_error": close,
            "rows": out}


def _fg_name(name: str) -> bool:
    """A foreground parameter of the regions family (``beta_<r>``, ``amp_<r>``)."""
    head, _, tail = name.partition("_")
    return head in ("beta", "amp") and tail.isdigit()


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
