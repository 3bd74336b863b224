"""Convergence verdicts: is a sampler's posterior fit to publish.

Every result carries ``meta["convergence"]``: a dict with ``converged`` (bool), ``reasons``
(plain sentences, one per failed criterion; empty when converged), ``criteria`` (the
thresholds) and ``per_parameter`` (the diagnostics behind the verdict).

MCMC (emcee, several independent ensembles)
--------------------------------------------
The walkers of one affine-invariant ensemble move together: an ensemble that has collapsed
onto one mode has walkers that agree with each other, so an R-hat between them detects
nothing. The adapter therefore runs ``n_ens >= 2`` ensembles started independently (over-
dispersed, from prior draws), and:

- **R-hat** is the rank-normalised split-R-hat of Vehtari et al. (2021) with one chain per
  *ensemble* (its draws in step order, walkers interleaved; the split puts the first half of
  the steps against the second);
- **bulk and tail ESS** are arviz's (Vehtari et al. 2021) on one chain per walker of every
  ensemble, and never more than the autocorrelation estimate n_steps n_walkers / tau (the
  smaller is used);
- **tau** is the integrated autocorrelation time, averaged over ensembles; it must be stable
  (grown by less than ``tau_rtol`` since the previous check, for every parameter) and the
  chain longer than ``tau_factor`` tau_max. The test is one-sided: a tau that is still growing
  is the sign of a chain still finding new parts of the posterior (the paper example's tail);
  a tau that falls by a few per cent between checks is the estimate's own noise (measured: 4 %
  between checks 500 steps apart on the quick start, whose ESS was already > 4000).

Converged means all four hold: R-hat < ``rhat_max`` for every parameter, tail ESS >=
``ess_min`` and bulk ESS >= ``ess_min``, tau not growing, length > ``tau_factor`` tau_max.
Beside them, ``ess_bulk_mc`` / ``ess_tail_mc`` are the sizes equivalent to the MC errors
(:func:`eorinfer.results.mcse.mcmc_mcse`: the half-ensemble spread where it is larger than the
ESS formula's error); every parameter whose ``*_mc`` size falls below ``ess_min`` is listed
in ``precision`` (printed as IMPRECISE), whether the run converged or not.

Nested sampling (dynesty)
-------------------------
The weighted samples' MC errors come from simulated replicate runs (dynesty's threads
resampled and their volumes jittered, :mod:`eorinfer.results.mcse`); the per-parameter bulk and
tail ESS are the sizes that give the same errors. The Kish effective sample size 1 / sum w^2 is
reported beside them but overstates the precision (it treats the weights as exact: 1.6-2.2
times too small errors on an exact toy); arviz's ESS on a resampled copy, whose duplicates
inflate it, is never used. Converged means the run stopped on its ``dlogz`` criterion (not on
a call limit) and the Kish ESS >= ``ess_min``: the run finished with enough distinct weighted
samples. Its precision is stated apart (``precision``: one sentence per parameter whose ESS
from the MC errors is below ``ess_min``; printed as IMPRECISE beside the verdict), because a
nested run that met its stopping rule can still carry large MC errors: on the paper example,
dz_T's 95 % quantile from 1600 live points (8 runs) has the error of 28 independent draws.

Precision beside every verdict
------------------------------
:func:`one_line` puts the precision statement (:func:`precision_text`) beside every verdict,
converged or not: ``IMPRECISE: ...`` naming the parameters whose ESS from their MC errors is
below ``ess_min``, or ``precise: ...`` with the smallest such ESS. An unconverged run is not
to be published either way; its precision still says how far it is from being usable.
:func:`with_precision` stores the same statement (``precision``, ``precise``) in the verdict
written to ``verdicts.json`` and printed by ``--json``, the referee's included.

References
----------
Vehtari A., Gelman A., Simpson D., Carpenter B., Buerkner P.-C., 2021, Bayesian Analysis 16,
667 (rank-normalised R-hat, bulk and tail ESS). Kish L., 1965, Survey Sampling.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from eorinfer.products.result import verdict_of as verdict_of  # the stored verdict
from eorinfer.results.mcse import equivalent_ess, mcmc_mcse

RHAT_MAX = 1.01
ESS_MIN = 400.0
TAU_FACTOR = 50.0
TAU_RTOL = 0.02


def default_criteria() -> dict[str, float]:
    """The thresholds of the verdict (see the module docstring)."""
    return {"rhat_max": RHAT_MAX, "ess_min": ESS_MIN, "tau_factor": TAU_FACTOR,
            "tau_rtol": TAU_RTOL}


def _az() -> Any:
    from eorinfer.products.result_io import _az as load

    return load()


def ensemble_diagnostics(chains: np.ndarray, tau: np.ndarray,
                         param_names: Sequence[str]) -> dict[str, dict[str, float]]:
    """Between-ensemble R-hat and bulk / tail ESS per parameter.

    Parameters
    ----------
    chains : ndarray, shape (n_ens, n_steps, n_walkers, n_param)
        Post-burn-in draws of each independent ensemble.
    tau : ndarray, shape (n_param,)
        Integrated autocorrelation time (steps) per parameter.
    param_names : sequence of str

    Returns
    -------
    dict
        ``name -> {"rhat", "ess_bulk", "ess_tail", "tau"}``; R-hat is NaN for one ensemble.
    """
    az = _az()
    c = np.asarray(chains, float)
    n_ens, n_steps, n_walk, n_par = c.shape
    out: dict[str, dict[str, float]] = {}
    tau_ess = n_ens * n_walk * n_steps / np.maximum(np.asarray(tau, float), 1.0)
    for j, name in enumerate(param_names):
        by_ens = c[:, :, :, j].reshape(n_ens, n_steps * n_walk)
        by_walker = np.swapaxes(c[:, :, :, j], 1, 2).reshape(n_ens * n_walk, n_steps)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rhat = float(az.rhat(by_ens, method="rank")) if n_ens > 1 and n_steps >= 4 \
                else float("nan")
            bulk = float(az.ess(by_walker, method="bulk")) if n_steps >= 4 else 0.0
            tail = float(az.ess(by_walker, method="tail")) if n_steps >= 4 else 0.0
        cap = float(tau_ess[j])
        out[name] = {"rhat": rhat, "ess_bulk": float(min(bulk, cap)),
                     "ess_tail": float(min(tail, cap)), "tau": float(tau[j])}
        # the sizes equivalent to the MC errors (the half-ensemble spread where it is larger)
        flat = np.swapaxes(c[:, :, :, j], 1, 2).reshape(-1)  # walker-major per ensemble
        if n_steps >= 4:
            err = mcmc_mcse(flat, out[name]["ess_bulk"], out[name]["ess_tail"], n_ens, n_walk)
            mc_bulk, mc_tail = equivalent_ess(flat, np.ones(flat.size), err)
            out[name].update(ess_bulk_mc=float(min(mc_bulk, out[name]["ess_bulk"])),
                             ess_tail_mc=float(min(mc_tail, out[name]["ess_tail"])))
    return out


def mcmc_verdict(per_param: dict[str, dict[str, float]], n_steps: int, n_ensembles: int,
                 tau_history: Sequence[Sequence[float]], criteria: dict[str, float] | None = None,
                 stopped_by: str = "") -> dict[str, Any]:
    """The convergence verdict of a multi-ensemble MCMC run.

    Parameters
    ----------
    per_param : dict
        From :func:`ensemble_diagnostics`.
    n_steps : int
        Steps per walker (whole chain, burn-in included).
    n_ensembles : int
    tau_history : sequence of sequence of float
        tau per parameter at each check, oldest first (the last is the current one).
    criteria : dict, optional
        Thresholds (default :func:`default_criteria`).
    stopped_by : str
        Why the run ended (``"converged"``, ``"steps"``, ``"wall_time"``, ``"fixed length"``).

    Returns
    -------
    dict
        ``converged``, ``reasons``, ``criteria``, ``per_parameter``, ``n_steps``,
        ``n_ensembles``, ``tau_max``, ``tau_rel_change``, ``stopped_by``.
    """
    crit = {**default_criteria(), **(criteria or {})}
    reasons: list[str] = []
    taus = np.array([v["tau"] for v in per_param.values()], float)
    tau_max = float(np.nanmax(taus)) if taus.size and np.any(np.isfinite(taus)) else float("inf")
    if n_ensembles < 2:
        reasons.append("one ensemble only: no between-ensemble R-hat (run >= 2 independent "
                       "ensembles, sampler.emcee.ensembles)")
    for name, d in per_param.items():
        if n_ensembles >= 2 and not (d["rhat"] < crit["rhat_max"]):
            reasons.append(f"R-hat({name}) = {d['rhat']:.3f} >= {crit['rhat_max']} between "
                           f"{n_ensembles} ensembles")
        low = min(d["ess_bulk"], d["ess_tail"])
        if not low >= crit["ess_min"]:
            reasons.append(f"ESS({name}) = {low:.0f} (bulk {d['ess_bulk']:.0f}, tail "
                           f"{d['ess_tail']:.0f}) < {crit['ess_min']:.0f}")
    precision = []
    for name, d in per_param.items():
        low = min(d.get("ess_bulk_mc", np.inf), d.get("ess_tail_mc", np.inf),
                  d["ess_bulk"], d["ess_tail"])
        if not low >= crit["ess_min"]:
            precision.append(f"ESS({name}) = {low:.0f} from its MC errors (the spread of the "
                             f"half-ensembles) < {crit['ess_min']:.0f} (a longer run)")
    if not n_steps > crit["tau_factor"] * tau_max:
        reasons.append(f"chain of {n_steps} steps < {crit['tau_factor']:.0f} tau_max = "
                       f"{crit['tau_factor'] * tau_max:.0f}")
    rel = float("nan")
    if len(tau_history) >= 2:
        now, before = np.asarray(tau_history[-1], float), np.asarray(tau_history[-2], float)
        rel = float(np.nanmax((now - before) / np.maximum(now, 1e-12)))
        if not rel < crit["tau_rtol"]:
            reasons.append(f"tau grew by {100 * rel:.1f} % since the last check (needs < "
                           f"{100 * crit['tau_rtol']:.0f} %)")
    else:
        reasons.append("tau checked once only: its stability is unknown")
    return {"converged": not reasons, "reasons": reasons, "precision": precision,
            "criteria": crit, "per_parameter": per_param, "n_steps": int(n_steps),
            "n_ensembles": int(n_ensembles), "tau_max": tau_max, "tau_rel_change": rel,
            "stopped_by": stopped_by}


def kish_ess(weights: np.ndarray) -> float:
    """Kish effective sample size 1 / sum w^2 of normalised weights."""
    w = np.asarray(weights, float)
    w = w / np.sum(w)
    return float(1.0 / np.sum(w**2))


def nested_verdict(weights: np.ndarray, param_names: Sequence[str], *, stopped_by: str,
                   dlogz_final: float, dlogz_target: float,
                   criteria: dict[str, float] | None = None,
                   samples: np.ndarray | None = None,
                   mcse: dict[str, dict[str, float]] | None = None) -> dict[str, Any]:
    """The convergence verdict of a nested-sampling run.

    Parameters
    ----------
    weights : ndarray, shape (n,)
        Posterior weights of the dead and live points.
    param_names : sequence of str
    stopped_by : str
        ``"dlogz"`` when the run met its stopping criterion, ``"maxcall"`` otherwise.
    dlogz_final : float
        ln Z added by the final live points (measured; NaN where not measurable).
    dlogz_target : float
        The stopping criterion.
    criteria : dict, optional
        Thresholds (default :func:`default_criteria`; ``ess_min`` is used).
    samples : ndarray, shape (n, n_param), optional
        The weighted samples; with ``mcse``, the per-parameter ESS is the one equivalent to
        the replicate-run MC errors (:func:`eorinfer.results.mcse.equivalent_ess`).
    mcse : dict, optional
        ``name -> {statistic -> MC error}`` from replicate runs. Without it the per-parameter
        ESS is the Kish ESS, which ignores the randomness of the weights themselves.

    Returns
    -------
    dict
        ``converged``, ``reasons``, ``criteria``, ``per_parameter`` (bulk and tail ESS per
        parameter), ``kish_ess``, ``stopped_by``.
    """
    crit = {**default_criteria(), **(criteria or {})}
    ess = kish_ess(weights)
    reasons = []
    measured = np.isfinite(dlogz_final)  # NaN: not measurable (dynamic runs)
    if stopped_by != "dlogz" or (measured and not dlogz_final <= dlogz_target * 1.000001
                                 + 1e-12):
        reasons.append(f"stopped by {stopped_by} with remaining dlogz = {dlogz_final:.3g} "
                       f"(target {dlogz_target})")
    per = {n: {"rhat": float("nan"), "ess_bulk": ess, "ess_tail": ess, "tau": float("nan")}
           for n in param_names}
    if mcse is not None and samples is not None:
        for j, name in enumerate(param_names):
            bulk, tail = equivalent_ess(samples[:, j], weights, mcse[name])
            per[name].update(ess_bulk=bulk, ess_tail=tail)
    if not ess >= crit["ess_min"]:
        reasons.append(f"Kish ESS = {ess:.0f} < {crit['ess_min']:.0f} (more live points)")
    precision = []
    for name, d in per.items():
        low = min(d["ess_bulk"], d["ess_tail"])
        if mcse is not None and not low >= crit["ess_min"]:
            precision.append(f"ESS({name}) = {low:.0f} (bulk {d['ess_bulk']:.0f}, tail "
                             f"{d['ess_tail']:.0f}) from its MC errors < {crit['ess_min']:.0f} "
                             "(more live points)")
    return {"converged": not reasons, "reasons": reasons, "precision": precision,
            "criteria": crit, "per_parameter": per, "kish_ess": ess, "stopped_by": stopped_by}


def precision_of(verdict: dict[str, Any]) -> list[str]:
    """The MC precision statement of any verdict, converged or not.

    One sentence per parameter whose ESS from its MC errors is below ``ess_min`` (empty:
    every parameter is precise). The verdict's own ``precision`` where it has one (emcee,
    dynesty); else (the referee, an old result) from its per-parameter sizes: ``ess_bulk_mc``
    / ``ess_tail_mc`` where stored, else ``ess_bulk`` / ``ess_tail`` (for importance and
    nested sampling the sizes equivalent to the MC errors).
    """
    if "precision" in verdict:
        return list(verdict["precision"] or [])
    need = float((verdict.get("criteria") or {}).get("ess_min") or ESS_MIN)
    out = []
    for name, d in (verdict.get("per_parameter") or {}).items():
        low = _mc_size(d)
        if not low >= need:
            out.append(f"ESS({name}) = {low:.0f} from its MC errors < {need:.0f}")
    return out


def _mc_size(d: dict[str, Any]) -> float:
    """The smaller of a parameter's sizes equivalent to its MC errors (NaN: none stored)."""
    keys = [k for k in ("ess_bulk_mc", "ess_tail_mc") if d.get(k) is not None] or \
        [k for k in ("ess_bulk", "ess_tail") if d.get(k) is not None]
    return float(min(float(d[k]) for k in keys)) if keys else float("nan")


def with_precision(verdict: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``verdict`` with ``precision`` (:func:`precision_of`) and ``precise`` set."""
    low = precision_of(verdict)
    return {**verdict, "precision": low, "precise": not low}


def precision_text(verdict: dict[str, Any]) -> str:
    """``IMPRECISE: ...`` or ``precise: ...``: the clause put beside every verdict."""
    low = precision_of(verdict)
    if low:
        more = f"; and {len(low) - 3} more" if len(low) > 3 else ""
        return "IMPRECISE: " + "; ".join(low[:3]) + more
    per = verdict.get("per_parameter") or {}
    sizes = {n: _mc_size(d) for n, d in per.items()}
    sizes = {n: e for n, e in sizes.items() if np.isfinite(e)}
    if not sizes:
        return "precision unknown (no per-parameter MC errors stored)"
    name = min(sizes, key=sizes.__getitem__)
    need = float((verdict.get("criteria") or {}).get("ess_min") or ESS_MIN)
    return (f"precise: every ESS from the MC errors >= {need:.0f} (smallest "
            f"{sizes[name]:.0f}, {name})")


def one_line(name: str, verdict: dict[str, Any]) -> str:
    """A one-line human verdict with its precision beside it, converged or not.

    e.g. ``emcee: NOT CONVERGED: R-hat(zT) = 1.05 >= 1.01; IMPRECISE: ESS(zT) = 120 ...``
    or ``dynesty: converged; precise: every ESS from the MC errors >= 400 (smallest 900, J0)``.
    """
    tail = "; " + precision_text(verdict)
    if verdict.get("converged"):
        return f"{name}: converged" + tail
    return f"{name}: NOT CONVERGED: " + "; ".join(verdict.get("reasons", [])[:4]) + tail
