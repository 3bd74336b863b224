"""UltraNest adapter (the only module that imports ultranest; an optional extra).

Reactive nested sampling (Buchner 2021) with MLFriends regions, run vectorised on the batch
likelihood. The result keeps every weighted dead point, ln Z and UltraNest's error of it, the
birth contour and live-point count of every point (rebuilt from UltraNest's tree of points),
the convergence verdict of :func:`eorinfer.results.convergence.nested_verdict` and MC errors
from UltraNest's bootstrapped weights (:func:`eorinfer.results.mcse.replicate_mcse`).

Install with ``pip install ultranest`` (or ``pip install 'eorinfer[thirdparty]'``); without it
the name ``ultranest`` is a one-line :class:`~eorinfer.errors.ConfigError`.

References
----------
Buchner J., 2021, JOSS 6, 3001 (UltraNest). Buchner J., 2016, Statistics and Computing 26, 383
(MLFriends). Buchner J., 2023, Statistics Surveys 17, 169 (nested sampling methods).
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import time
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np

from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import nested_verdict
from eorinfer.results.mcse import point_statistics, replicate_mcse
from eorinfer.samplers.base import (
    BatchLogLike,
    BatchTransform,
    Posterior,
    Sampler,
    checkpoint_path,
)
from eorinfer.samplers.dynesty import live_counts


def require_package(module: str, name: str, dist: str) -> None:
    """Raise a one-line :class:`ConfigError` naming ``sampler.name`` unless ``module`` imports.

    Parameters
    ----------
    module : str
        The importable module (e.g. ``"ultranest"``).
    name : str
        The sampler's name (the configured ``sampler.name``).
    dist : str
        The distribution to install (e.g. ``"ultranest"``).
    """
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ConfigError("sampler.name", name, f"an installed {module}: pip install {dist} "
                          "(or pip install 'eorinfer[thirdparty]')")


class UltraNestSampler(Sampler):
    """Nested sampling with UltraNest's ``ReactiveNestedSampler``.

    ``default_kwargs``: ``min_num_live_points`` (400), ``dlogz`` (target error of ln Z, 0.5),
    ``frac_remain`` (stop when the live points hold less than this fraction of Z, 0.01; its
    ln(1 + frac_remain) is the verdict's dlogz target), ``min_ess`` (UltraNest's own ESS target,
    400), ``max_ncalls`` (likelihood-call cap, None), ``num_bootstraps`` (bootstrapped weight
    sets behind the MC errors, 30) and ``ess_min`` (bulk and tail ESS needed for the verdict
    ``converged``, 400).

    UltraNest draws from numpy's global generator: it is seeded with ``seed`` for the run and
    its previous state restored after it (same seed, same result). With ``outdir``, UltraNest's
    log folder ``outdir/ultranest`` holds its checkpoint and ``resume=True`` continues it.
    """

    name: ClassVar[str] = "ultranest"
    evidence: ClassVar[bool] = True
    """Runs return ln Z and its error: ``eorinfer compare`` may run its grid with it."""
    default_kwargs: ClassVar[dict[str, Any]] = {
        "min_num_live_points": 400, "dlogz": 0.5, "frac_remain": 0.01, "min_ess": 400,
        "max_ncalls": None, "num_bootstraps": 30, "ess_min": 400.0}

    def __init__(self, **kwargs: Any) -> None:
        require_package("ultranest", self.name, "ultranest")
        super().__init__(**kwargs)

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Run (or resume) UltraNest; see :meth:`Sampler.run` (``pool`` is not used)."""
        import ultranest

        post = Posterior(likelihood, priors)
        kw = self.kwargs
        log_dir = checkpoint_path(outdir, "ultranest")
        t0 = time.perf_counter()
        with _seeded_global_numpy(seed):
            sampler = ultranest.ReactiveNestedSampler(
                list(priors.free_names), BatchLogLike(post, -1e300), BatchTransform(post),
                vectorized=True, num_bootstraps=int(kw["num_bootstraps"]),
                log_dir=None if log_dir is None else str(log_dir),
                resume="resume" if resume else "overwrite")
            with _quiet("ultranest", progress):  # UltraNest's logger exists from here on
                res = sampler.run(min_num_live_points=int(kw["min_num_live_points"]),
                                  dlogz=float(kw["dlogz"]),
                                  frac_remain=float(kw["frac_remain"]),
                                  min_ess=int(kw["min_ess"]), max_ncalls=kw["max_ncalls"],
                                  show_status=bool(progress), viz_callback=False)
        wall = time.perf_counter() - t0
        return self._result(res, sampler.root, priors, seed, wall, post.n_calls, resume,
                            config_hash)

    def _result(self, res: dict[str, Any], root: Any, priors: PriorSet, seed: int, wall: float,
                n_calls_here: int, resume: bool, config_hash: str) -> Result:
        """UltraNest's results as a :class:`Result` with its MC errors and verdict."""
        kw = self.kwargs
        ws = res["weighted_samples"]
        w = np.asarray(ws["weights"], float)
        w = w / np.sum(w)
        samples = np.asarray(ws["points"], float)
        logl = np.asarray(ws["logl"], float)
        mcse = bootstrap_errors(samples, np.asarray(ws["bootstrapped_weights"], float),
                                priors.free_names)
        n_calls = int(res["ncall"])
        hit_cap = kw["max_ncalls"] is not None and n_calls >= int(kw["max_ncalls"])
        target = math.log1p(float(kw["frac_remain"]))
        verdict = nested_verdict(w, priors.free_names,
                                 stopped_by="maxcall" if hit_cap else "dlogz",
                                 dlogz_final=float(res["logzerr_tail"]), dlogz_target=target,
                                 criteria={"ess_min": float(kw["ess_min"])},
                                 samples=samples, mcse=mcse)
        birth = birth_contours(root, logl)
        meta = {"wall_s": wall, "n_calls": n_calls, "n_calls_this_run": n_calls_here,
                "n_iter": int(res["niter"]), "resumed": bool(resume),
                "min_num_live_points": int(kw["min_num_live_points"]),
                "logzerr_bs": float(res["logzerr_bs"]),
                "logzerr_tail": float(res["logzerr_tail"]),
                "converged": bool(verdict["converged"]), "convergence": verdict,
                "kish_ess": float(verdict["kish_ess"]), "mcse": mcse,
                "mcse_method": f"sd over UltraNest's {int(kw['num_bootstraps'])} bootstrapped "
                               "weight sets",
                "logl_birth_from": "tree" if birth is not None else "none"}
        nlive = None if birth is None else live_counts(logl, birth)
        return Result(samples=samples, weights=w, log_likelihood=logl,
                      log_prior=np.asarray(priors.ln_prob(samples), float),
                      param_names=priors.free_names, sampler=self.name, n_chains=1,
                      logz=float(res["logz"]), logzerr=float(res["logzerr"]), seed=seed,
                      config_hash=config_hash, meta=meta, logl_birth=birth, nlive=nlive)


@contextlib.contextmanager
def _quiet(logger_name: str, progress: bool) -> Iterator[None]:
    """Hold a library's logger to warnings (its INFO lines only with ``progress``)."""
    logger = logging.getLogger(logger_name)
    level = logger.level
    if not progress:
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


@contextlib.contextmanager
def _seeded_global_numpy(seed: int) -> Iterator[None]:
    """Set numpy's global generator from ``seed`` for UltraNest (which draws from it only).

    The state is that of a ``RandomState`` seeded from ``seed``'s own stream; the state the
    caller had is restored afterwards, so nothing outside the run sees a change.
    """
    state = np.random.get_state()  # noqa: NPY002 - UltraNest uses the legacy global state
    entropy = int(np.random.SeedSequence([int(seed), 0x756E]).generate_state(1)[0])
    np.random.set_state(np.random.RandomState(entropy).get_state())  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def bootstrap_errors(samples: np.ndarray, boot_weights: np.ndarray,
                     names: Any) -> dict[str, dict[str, float]]:
    """MC errors of each parameter's mean, sd, 5 % and 95 % quantiles over bootstrapped weights.

    UltraNest computes, beside the run's weights, ``num_bootstraps`` weight sets of the same
    points, each from a random subset of the root live points and their sub-trees (a
    bootstrap over the run's threads, as dynesty's ``resample_run``). The sd of a summary
    over them is its MC error.

    Parameters
    ----------
    samples : ndarray, shape (n, P)
    boot_weights : ndarray, shape (n, B)
        B >= 2 bootstrapped weight sets (any normalisation).
    names : sequence of str
        The P parameter names.

    Returns
    -------
    dict
        ``name -> {statistic -> MC standard error}``.
    """
    reps: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    for b in range(boot_weights.shape[1]):
        wb = boot_weights[:, b]
        if not np.sum(wb) > 0:
            continue
        for j, name in enumerate(names):
            reps[name].append(point_statistics(samples[:, j], wb))
    return {name: replicate_mcse(r) for name, r in reps.items()}


def birth_contours(root: Any, logl: np.ndarray) -> np.ndarray | None:
    """ln L of the contour each dead point was born in, from UltraNest's tree of points.

    Each node of the tree was drawn above its parent's ln L (the root's children from the
    whole prior), so its birth contour is its parent's ln L (-inf for a root child).

    Parameters
    ----------
    root : ultranest TreeNode
        ``ReactiveNestedSampler.root`` after the run.
    logl : ndarray, shape (n,)
        The run's dead points' ln L, sorted.

    Returns
    -------
    ndarray, shape (n,), or None
        In the order of ``logl``; None when the tree's points are not the dead points.
    """
    values, births = [], []
    stack = [(child, -np.inf) for child in root.children]
    while stack:
        node, parent_value = stack.pop()
        values.append(float(node.value))
        births.append(float(parent_value))
        stack.extend((c, float(node.value)) for c in node.children)
    v, b = np.asarray(values), np.asarray(births)
    order = np.argsort(v, kind="stable")
    if v.size != logl.size or not np.allclose(v[order], logl, rtol=0, atol=1e-9):
        return None
    birth = b[order]
    return birth if np.all(birth < logl) else None

