"""The tolerance study's table: per-draw biases, per-level summary and the detection line.

Rows and summary are plain dicts (one key per column) so that they go to CSV and JSON as they
are (:mod:`eorinfer.pipeline.tolerance_io`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.antenna_errors import KINDS, LEVEL_UNITS
from eorinfer.inference.fitter import FitOutcome, SpectrumFitter


@dataclass(frozen=True)
class ToleranceResult:
    """Outcome of :func:`run_tolerance`.

    Attributes
    ----------
    rows : list of dict
        One per (kind, level, draw): estimates, biases against the error-free fit, biases in
        posterior sd (``z_<name>``), ``max_abs_z`` and ``flagged``.
    summary : list of dict
        One per (kind, level): median and max over draws of ``max_abs_z``, fraction flagged,
        median ``chi2`` (of the noiseless data: the systematic misfit; compare with ``dof``)
        and the fraction of fits that failed or hit a domain boundary.
    thresholds : dict
        Per kind, the smallest level whose median ``max_abs_z`` exceeds the threshold or
        where most fits fail (None if none does).
    reference : dict
        Truth, the error-free fit, the posterior sd, the error-free bias against the truth,
        and the fit of the simulated error-free spectrum (``design_fit``, ``design_bias_z``,
        ``design_chi2``: the design's own chromaticity).
    meta : dict
        Settings, labels and provenance.
    """

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    thresholds: dict[str, float | None]
    reference: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)


def quantity_names(fit_names: tuple[str, ...]) -> tuple[str, ...]:
    """Names of the study's quantities: the fitted 21 cm parameters, then the trough."""
    return tuple(fit_names) + ("trough_nu", "trough_mk")


def bias_row(kind: str, level: float, draw: int, outcome: FitOutcome, ref: FitOutcome,
             sd: FloatArray, fitter: SpectrumFitter, threshold: float) -> dict[str, Any]:
    """One row of :class:`ToleranceResult`: a draw's estimates and biases against ``ref``.

    Parameters
    ----------
    kind : str
        Error kind.
    level : float
        Its rms level.
    draw : int
        Draw index.
    outcome, ref : FitOutcome
        The draw's fit and the error-free fit.
    sd : ndarray, shape (n_fit + 2,)
        Posterior sd of the quantities (:func:`quantity_names`).
    fitter : SpectrumFitter
    threshold : float
        A row is ``flagged`` when its largest |bias| / sd exceeds it.

    Returns
    -------
    dict
    """
    names = quantity_names(fitter.fit_names)
    est = np.concatenate([outcome.signal_theta[fitter.fit_idx], outcome.trough])
    base = np.concatenate([ref.signal_theta[fitter.fit_idx], ref.trough])
    bias = est - base
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sd > 0, bias / sd, np.where(bias == 0, 0.0, np.inf))
    row: dict[str, Any] = {"kind": kind, "level": float(level), "unit": LEVEL_UNITS[kind],
                           "draw": int(draw), "success": outcome.success, "chi2": outcome.chi2}
    for name, e, b, zz in zip(names, est, bias, z, strict=True):
        row[name] = float(e)
        row[f"bias_{name}"] = float(b)
        row[f"z_{name}"] = float(zz)
    row["max_abs_z"] = float(np.max(np.abs(z))) if np.all(np.isfinite(z)) else float("inf")
    row["flagged"] = bool(row["max_abs_z"] > threshold)
    return row


def summarise(rows: list[dict[str, Any]], threshold: float) -> tuple[list[dict[str, Any]],
                                                                     dict[str, float | None]]:
    """Per (kind, level) statistics over draws and the per-kind detection line.

    Parameters
    ----------
    rows : list of dict
        Rows of :class:`ToleranceResult`.
    threshold : float
        Bias threshold in posterior sd.

    Returns
    -------
    summary : list of dict
    thresholds : dict
    """
    summary, line = [], {}
    keys = sorted({(r["kind"], r["level"]) for r in rows}, key=lambda k: (KINDS.index(k[0]),
                                                                           k[1]))
    for kind, level in keys:
        sel = [r for r in rows if r["kind"] == kind and r["level"] == level]
        zmax = np.array([r["max_abs_z"] for r in sel])
        entry = {"kind": kind, "level": level, "unit": LEVEL_UNITS[kind], "n_draws": len(sel),
                 "median_max_abs_z": float(np.median(zmax)), "max_max_abs_z": float(zmax.max()),
                 "fraction_flagged": float(np.mean([r["flagged"] for r in sel])),
                 "median_chi2": float(np.median([r["chi2"] for r in sel])),
                 "fraction_failed": float(np.mean([not r["success"] for r in sel]))}
        for name in [k[2:] for k in sel[0] if k.startswith("z_")]:
            zs = np.array([r[f"z_{name}"] for r in sel])
            entry[f"rms_z_{name}"] = float(np.sqrt(np.mean(zs**2)))
        summary.append(entry)
        if kind not in line:
            line[kind] = None
        if line[kind] is None and (entry["median_max_abs_z"] > threshold
                                   or entry["fraction_failed"] > 0.5):
            line[kind] = level
    return summary, line
