"""nautilus adapter (the only module that imports nautilus; an optional extra).

nautilus (Lange 2023) explores the posterior with nested shells whose bounds neural networks
learn, then importance-samples the shells: every point has a weight (its shell's volume per
point times its likelihood) and ln Z is the sum over shells. The result keeps the points of
the sampling phase (``discard_exploration``, the unbiased estimate), ln Z with its error from
the shells' sampling variance (:func:`shell_logz_error`), the verdict of
:func:`eorinfer.results.convergence.nested_verdict` and the delta-method MC errors of the
weighted estimates (:func:`eorinfer.results.mcse.importance_mcse`). There are no birth
contours: nautilus is not a sequence of replaced live points.

Install with ``pip install nautilus-sampler`` (or ``pip install 'eorinfer[thirdparty]'``);
without it the name ``nautilus`` is a one-line :class:`~eorinfer.errors.ConfigError`.

References
----------
Lange J. U., 2023, MNRAS 525, 3181 (nautilus).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any, ClassVar

import numpy as np

from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import nested_verdict
from eorinfer.results.mcse import importance_mcse
from eorinfer.samplers.base import (
    BatchLogLike,
    BatchTransform,
    Posterior,
    Sampler,
    checkpoint_path,
)
from eorinfer.samplers.ultranest import require_package


class NautilusSampler(Sampler):
    """Importance nested sampling with nautilus' ``Sampler``.

    ``default_kwargs``: ``n_live`` (live points of the exploration, 2000), ``f_live`` (stop
    exploring when the live set holds less than this fraction of Z, 0.01; ln(1 + f_live) is
    the verdict's dlogz target), ``n_eff`` (effective sample size to reach, 10000),
    ``n_networks`` (neural networks per bound, 4), ``n_like_max`` (likelihood-call cap, None),
    ``discard_exploration`` (keep only the sampling phase's points, True) and ``ess_min`` (bulk
    and tail ESS needed for the verdict ``converged``, 400).

    With ``outdir`` the run is checkpointed to ``outdir/nautilus.hdf5`` (needs h5py) and
    ``resume=True`` continues it; ``pool`` (with ``map``) evaluates the likelihood.
    """

    name: ClassVar[str] = "nautilus"
    evidence: ClassVar[bool] = True
    """Runs return ln Z and its error: ``eorinfer compare`` may run its grid with it."""
    default_kwargs: ClassVar[dict[str, Any]] = {
        "n_live": 2000, "f_live": 0.01, "n_eff": 10000, "n_networks": 4, "n_like_max": None,
        "discard_exploration": True, "ess_min": 400.0}

    def __init__(self, **kwargs: Any) -> None:
        require_package("nautilus", self.name, "nautilus-sampler")
        super().__init__(**kwargs)

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Run (or resume) nautilus; see :meth:`Sampler.run`."""
        import nautilus

        post = Posterior(likelihood, priors)
        kw = self.kwargs
        path = checkpoint_path(outdir, "nautilus.hdf5")
        if path is not None and not resume:
            path.unlink(missing_ok=True)
        t0 = time.perf_counter()
        sampler = nautilus.Sampler(BatchTransform(post), BatchLogLike(post), n_dim=post.ndim,
                                   n_live=int(kw["n_live"]), n_networks=int(kw["n_networks"]),
                                   vectorized=True, pass_dict=False, pool=pool,
                                   seed=int(np.random.SeedSequence([int(seed), 0x6E61])
                                            .generate_state(1)[0]),
                                   filepath=None if path is None else str(path),
                                   resume=bool(resume))
        cap = np.inf if kw["n_like_max"] is None else int(kw["n_like_max"])
        success = sampler.run(f_live=float(kw["f_live"]), n_eff=float(kw["n_eff"]),
                              n_like_max=cap, discard_exploration=bool(kw["discard_exploration"]),
                              verbose=bool(progress))
        wall = time.perf_counter() - t0
        points, log_w, log_l = sampler.posterior()
        meta_run = {"n_calls": int(sampler.n_like), "n_eff_nautilus": float(sampler.n_eff),
                    "n_shells": len(sampler.bounds), "success": bool(success)}
        return self._result(np.asarray(points, float), np.asarray(log_w, float),
                            np.asarray(log_l, float), float(sampler.log_z),
                            shell_logz_error(sampler), priors, seed, wall, meta_run, resume,
                            config_hash)

    def _result(self, points: np.ndarray, log_w: np.ndarray, log_l: np.ndarray, logz: float,
                logzerr: float, priors: PriorSet, seed: int, wall: float,
                meta_run: dict[str, Any], resume: bool, config_hash: str) -> Result:
        """nautilus' weighted points as a :class:`Result` with its MC errors and verdict."""
        kw = self.kwargs
        w = np.exp(log_w - np.max(log_w))
        w /= np.sum(w)
        mcse = {n: importance_mcse(points[:, j], w) for j, n in enumerate(priors.free_names)}
        verdict = nested_verdict(w, priors.free_names,
                                 stopped_by="dlogz" if meta_run["success"] else "maxcall",
                                 dlogz_final=float("nan"),
                                 dlogz_target=math.log1p(float(kw["f_live"])),
                                 criteria={"ess_min": float(kw["ess_min"])},
                                 samples=points, mcse=mcse)
        meta = {"wall_s": wall, **meta_run, "resumed": bool(resume),
                "n_live": int(kw["n_live"]), "converged": bool(verdict["converged"]),
                "convergence": verdict, "kish_ess": float(verdict["kish_ess"]), "mcse": mcse,
                "mcse_method": "delta method of the self-normalised importance weights "
                               "(nautilus' shells)"}
        return Result(samples=points, weights=w, log_likelihood=log_l,
                      log_prior=np.asarray(priors.ln_prob(points), float),
                      param_names=priors.free_names, sampler=self.name, n_chains=1,
                      logz=logz, logzerr=logzerr, seed=seed, config_hash=config_hash,
                      meta=meta)


def shell_logz_error(sampler: Any) -> float:
    """The sd of nautilus' ln Z from each shell's sampling variance and its volume's error.

    ln Z = ln sum_s Z_s with Z_s = V_s mean_s(L): shell s holds n_s points drawn uniformly in
    it, so its mean likelihood has variance Var_s(L) / n_s. Its volume V_s is estimated by
    nautilus from two acceptance fractions, each binomial: the bound's (a point of the bound's
    outer ellipsoids accepted by its networks, ``1 - n_reject / n_sample``) and the shell's (a
    point of the bound in no inner bound, ``n_s / n_sampled``); a fraction f from m draws has
    Var(ln f) = (1 - f) / (f m). The shells are treated as independent:
    Var(Z) = sum_s [V_s^2 Var_s(L) / n_s + Z_s^2 Var(ln V_s)] and sd(ln Z) = sqrt(Var(Z)) / Z.

    Parameters
    ----------
    sampler : nautilus.Sampler
        After ``run``; the points ``posterior()`` returns (the sampling phase's only when the
        exploration is discarded).

    Returns
    -------
    float
        sd of ln Z (dimensionless); inf when no shell holds a point.
    """
    discard = bool(sampler.discard_exploration and sampler.explored)
    parts = []
    for s, ll in enumerate(sampler.log_l):
        start = int(sampler.shell_end_exp[s]) if discard else 0
        ll = np.asarray(ll[start:], float)
        drawn = float(sampler.shell_n_sample[s]
                      - (sampler.shell_n_sample_exp[s] if discard else 0))
        if ll.size:
            bound = sampler.bounds[s]
            var_lv = _ln_fraction_var(ll.size / max(drawn, 1.0), drawn)
            n_b = float(getattr(bound, "n_sample", 0) or 0)
            if n_b > 0:
                var_lv += _ln_fraction_var(1.0 - float(bound.n_reject) / n_b, n_b)
            parts.append((float(sampler.shell_log_v[s]), ll, var_lv))
    if not parts:
        return float("inf")
    top = max(lv + float(np.max(ll)) for lv, ll, _ in parts)
    z, var = 0.0, 0.0
    for lv, ll, var_lv in parts:
        t = np.exp(lv + ll - top)  # V_s L_i in units of the largest term
        z_s = float(np.mean(t))
        z += z_s
        var += z_s**2 * var_lv + (float(np.var(t, ddof=1)) / ll.size if ll.size > 1 else 0.0)
    return float(np.sqrt(var) / z) if z > 0 else float("inf")


def _ln_fraction_var(f: float, m: float) -> float:
    """Var(ln f) of a binomial fraction ``f`` from ``m`` draws (0 for f = 1)."""
    if not (0.0 < f <= 1.0) or m <= 0:
        return 0.0
    return (1.0 - f) / (f * m)
