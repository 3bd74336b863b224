"""Posterior draws of the 21 cm model and of the foreground-subtracted spectrum.

Used by the report's signal-recovery figures and by the residual checks; it needs only a
:class:`~eorinfer.inference.build.Problem` and a :class:`~eorinfer.products.result.Result`.
"""

from __future__ import annotations

import numpy as np

from eorinfer.inference.build import Problem
from eorinfer.products.result import Result


def posterior_signal_draws(problem: Problem, result: Result, n: int = 200,
                           rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
    """Posterior draws of the 21 cm model and of T_obs - T_fg (both in mK).

    For a marginalised run the foreground coefficients of each draw are drawn from their
    conditional (Gaussian) posterior given the 21 cm parameters.

    Parameters
    ----------
    problem : Problem
    result : Result
    n : int
        Number of draws.
    rng : numpy.random.Generator, optional

    Returns
    -------
    dict
        ``model_mk`` and ``residual_mk`` (n, n_freq), ``theta`` (n, n_param_full): 21 cm
        parameters, foreground coefficients, then the fitted noise parameters if any.
    """
    gen = rng if rng is not None else np.random.default_rng(result.seed)
    eq = result.equal_weight()
    pick = eq[gen.choice(eq.shape[0], size=min(n, eq.shape[0]), replace=False)]
    full = problem.priors.full(pick)
    sky = problem.sky_model
    if problem.marginalised:
        thetas = []
        for phi in full:
            mean, cov = problem.likelihood.conditional_foreground(phi)
            a = gen.multivariate_normal(mean, cov, method="cholesky")
            # (21 cm, a, fitted noise) as in the full likelihood
            thetas.append(np.concatenate([phi[:sky.n_signal], a, phi[sky.n_signal:]]))
        theta = np.array(thetas)
    else:
        theta = full
    n_fg = len(sky.foreground.param_names)
    phi, a = theta[:, :sky.n_signal], theta[:, sky.n_signal:sky.n_signal + n_fg]
    model_mk = 1e3 * sky.signal_k(phi)
    resid_mk = 1e3 * (problem.data.t_k[None, :] - sky.foreground(a))
    return {"model_mk": model_mk, "residual_mk": resid_mk, "theta": theta}
