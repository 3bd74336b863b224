"""Residuals and the posterior-predictive band of a fit (the report's measured-data mode).

For posterior draws theta_k (foreground coefficients drawn from their conditional posterior
when marginalised) the full model T_k = T_fg(a_k) + T_21(phi_k) and a predictive draw
T_k + sigma_k z_k (z standard normal, sigma_k the noise of that draw: fitted or fixed) are
formed. The residual is T_obs minus the median model; its rms and chi^2 = sum (r / sigma)^2
with sigma the median noise, and dof = n_freq - k (k: every free parameter, marginalised
foreground coefficients included).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eorinfer._typing import FloatArray


def draw_sigma(problem: Any, theta: FloatArray) -> FloatArray:
    """Noise sd (K) of each full draw, shape (n, n_freq).

    Parameters
    ----------
    problem : Problem
    theta : ndarray, shape (n, n_sky + n_noise)
        Draws in the order of :func:`eorinfer.inference.draws.posterior_signal_draws`.
    """
    from eorinfer.inference.measured import weights_of

    data = problem.data
    n_sky = len(problem.sky_model.param_names)
    th = np.atleast_2d(theta)
    if th.shape[1] == n_sky:
        return np.broadcast_to(np.asarray(data.sigma_k, float), (th.shape[0], data.t_k.size))
    s0 = th[:, n_sky]
    idx = th[:, n_sky + 1] if th.shape[1] > n_sky + 1 else np.zeros(th.shape[0])
    lnx = np.log(np.asarray(data.freq_mhz, float) / problem_ref_freq(problem))
    return s0[:, None] * np.exp(idx[:, None] * lnx) / np.sqrt(weights_of(data))[None, :]


def problem_ref_freq(problem: Any) -> float:
    """nu_0 of the noise power law (the foreground reference frequency)."""
    return float(problem.sky_model.foreground.ref_freq_mhz)


def posterior_predictive(problem: Any, result: Any, n: int = 200,
                         rng: np.random.Generator | None = None) -> dict[str, Any]:
    """Posterior-predictive draws and residual statistics of one result.

    Parameters
    ----------
    problem : Problem
    result : Result
    n : int
        Number of posterior draws.
    rng : numpy.random.Generator, optional
        Default: seeded from the result's seed.

    Returns
    -------
    dict
        ``model_k`` (n, n_freq), ``predictive_k`` (n, n_freq), ``residual_k`` (n_freq,),
        ``sigma_k`` (n_freq,: median noise), ``rms_k``, ``chi2``, ``dof``, ``chi2_dof``,
        ``k`` (free parameters), ``signal_mk`` (n, n_freq), ``verdict`` (see
        :func:`chi2_verdict`).
    """
    from eorinfer.inference.draws import posterior_signal_draws

    gen = rng if rng is not None else np.random.default_rng(int(result.seed) + 99)
    d = posterior_signal_draws(problem, result, n=n, rng=gen)
    theta = np.asarray(d["theta"])
    n_sky = len(problem.sky_model.param_names)
    model = problem.sky_model(theta[:, :n_sky])
    sig = np.asarray(draw_sigma(problem, theta))
    pred = model + sig * gen.standard_normal(model.shape)
    t = np.asarray(problem.data.t_k, float)
    resid = t - np.median(model, axis=0)
    s_med = np.median(sig, axis=0)
    k = int(problem.priors.ndim + (len(problem.fg_priors) if problem.marginalised else 0))
    chi2 = float(np.sum((resid / s_med) ** 2))
    dof = int(t.size - k)
    out = {"model_k": model, "predictive_k": pred, "residual_k": resid, "sigma_k": s_med,
            "rms_k": float(np.sqrt(np.mean(resid**2))), "chi2": chi2, "dof": dof,
            "chi2_dof": chi2 / dof if dof > 0 else float("nan"), "k": k,
            "signal_mk": np.asarray(d["model_mk"])}
    out["verdict"] = chi2_verdict(chi2, dof)
    return out


def chi2_verdict(chi2: float, dof: int) -> str:
    """'consistent' when chi^2 is within 3 sd (sqrt(2 dof)) of dof, else a plain warning."""
    if dof <= 0:
        return "no degrees of freedom left"
    z = (chi2 - dof) / np.sqrt(2.0 * dof)
    if abs(z) <= 3.0:
        return "consistent with the noise"
    side = "above" if z > 0 else "below"
    return (f"NOT consistent: chi^2 is {abs(z):.1f} sd {side} dof (the model or the noise "
            "model does not describe the data)")
