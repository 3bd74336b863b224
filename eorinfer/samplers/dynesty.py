"""dynesty adapter (the only module that imports dynesty).

Static (``NestedSampler``) or dynamic (``DynamicNestedSampler``) nested sampling with a
checkpoint file ``dynesty.pkl`` in the output folder (dynesty writes it atomically every
``checkpoint_every`` seconds); ``resume=True`` restores it and continues. The result keeps
every weighted sample, ln Z and its error.
"""

from __future__ import annotations

import os
import pickle
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from eorinfer.config.inference import SamplerConfig, check_dynesty_runs
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import nested_verdict
from eorinfer.results.mcse import (
    STATISTICS,
    batch_statistics,
    nested_replicate_weights,
    point_statistics,
    spread_mcse,
)
from eorinfer.samplers.base import Posterior, Sampler, checkpoint_path
from eorinfer.utils.console import ProgressLine, progress_bars
from eorinfer.utils.interrupt import (
    DEFER_MAX_S,
    checkpoint_on_interrupt,
    deferred,
    safe_point,
)
from eorinfer.utils.io import atomic_write_bytes

REPLICATE_CELLS = 1_000_000  # replicates x points handled at once (about 0.15 GB at peak)


class DynestySampler(Sampler):
    """Nested sampling with dynesty (Speagle 2020).

    ``default_kwargs`` (those of ``[sampler.dynesty]`` and ``sampler.checkpoint_every_s``,
    :meth:`~eorinfer.config.inference.SamplerConfig.kwargs_for`): ``nlive``, ``dynamic``,
    ``bound``, ``sample``, ``dlogz`` (static stopping criterion), ``checkpoint_every`` (s),
    ``maxcall``, ``ess_min`` (bulk and tail ESS needed for the verdict ``converged``; see
    :func:`eorinfer.results.convergence.nested_verdict`), ``mcse_replicates`` (simulated
    replicate runs behind the MC errors, :func:`replicate_errors`).

    References
    ----------
    Speagle J. S., 2020, MNRAS 493, 3132. Skilling J., 2006, Bayesian Analysis 1, 833.
    Higson E. et al., 2019, Statistics and Computing 29, 891 (dynamic nested sampling).
    """

    name: ClassVar[str] = "dynesty"
    default_kwargs: ClassVar[dict[str, Any]] = SamplerConfig().kwargs_for("dynesty")

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Run (or resume) nested sampling; see :meth:`Sampler.run`.

        With ``runs`` = K > 1, K independent static runs of ``nlive`` / K live points each
        (seeds ``[seed, k]``) are merged (``dynesty.utils.merge_runs``) into one run; each
        finished run is kept in ``dynesty_run{k}.done.pkl`` (run 0's checkpoint is
        ``dynesty.pkl``, run k's ``dynesty_run{k}.pkl``), so a resumed fit redoes none of them.
        """
        from dynesty import utils as dyfunc

        post = Posterior(likelihood, priors)
        kw = self.kwargs
        n_runs = int(kw["runs"])
        check_dynesty_runs(int(kw["nlive"]), n_runs, bool(kw["dynamic"]), post.ndim)
        per_run = int(kw["nlive"]) // n_runs
        if not resume:
            _remove_sub_runs(outdir)
        t0 = time.perf_counter()
        runs, restored = [], False
        for k in range(n_runs):
            res_k, was_restored = self._one_run(post, k, per_run, seed, outdir, resume, pool,
                                                progress)
            runs.append(res_k)
            restored = restored or was_restored
        res = runs[0] if n_runs == 1 else dyfunc.merge_runs(runs, print_progress=False)
        return self._result(res, runs, priors, seed, time.perf_counter() - t0, restored,
                            config_hash)

    def _one_run(self, post: Posterior, k: int, nlive: int, seed: int,
                 outdir: str | os.PathLike[str] | None, resume: bool, pool: Any,
                 progress: bool) -> tuple[Any, bool]:
        """Run (or resume, or reload) independent run ``k``; (its dynesty Results, restored)."""
        import dynesty

        kw = self.kwargs
        done = checkpoint_path(outdir, f"dynesty_run{k}.done.pkl") if kw["runs"] > 1 else None
        if resume and done is not None and done.is_file():
            with open(done, "rb") as fh:
                return pickle.load(fh), True
        path = checkpoint_path(outdir, "dynesty.pkl" if k == 0 else f"dynesty_run{k}.pkl")
        cls = dynesty.DynamicNestedSampler if kw["dynamic"] else dynesty.NestedSampler
        restored = bool(resume and path is not None and path.is_file())
        rng = np.random.default_rng(seed if k == 0 else [int(seed), k])
        if restored:
            sampler = cls.restore(str(path), pool=pool)
        else:
            sampler = cls(post.log_like, post.prior_transform, post.ndim, nlive=nlive,
                          bound=kw["bound"], sample=kw["sample"], rstate=rng, pool=pool,
                          queue_size=getattr(pool, "size", None) if pool is not None else None)
        pbar, printer = _printer(progress, k, int(kw["runs"]), sampler)
        # print_progress is always on: the printer is where an interrupt is let through,
        # between two iterations (see _IterationEnd)
        run_kw: dict[str, Any] = {"print_progress": True, "maxcall": kw["maxcall"],
                                  "print_func": _IterationEnd(sampler, printer),
                                  "checkpoint_file": str(path) if path else None,
                                  "checkpoint_every": float(kw["checkpoint_every"]),
                                  "resume": restored}
        if kw["dynamic"]:
            run_kw["nlive_init"] = nlive
            run_kw["dlogz_init"] = float(kw["dlogz"])
        else:
            run_kw["dlogz"] = float(kw["dlogz"])
        saved: list[str] = []  # a remark of the save on interrupt, if any
        try:
            with checkpoint_on_interrupt(
                    lambda: path and _save_on_interrupt(sampler, path, saved),
                    mid_step=lambda: _mid_iteration_remark(path),
                    remark=lambda: saved[0] if saved else None), deferred():
                sampler.run_nested(**run_kw)
        finally:
            if pbar is not None:
                pbar.close()
        res = sampler.results
        if done is not None:
            atomic_write_bytes(done, pickle.dumps(res))
        return res, restored

    def _result(self, res: Any, runs: list[Any], priors: PriorSet, seed: int, wall: float,
                restored: bool, config_hash: str) -> Result:
        """The merged run as a :class:`Result` with its MC errors and verdict."""
        kw = self.kwargs
        logwt = np.asarray(res["logwt"], float)
        w = np.exp(logwt - np.max(logwt))
        w /= np.sum(w)
        samples = np.asarray(res["samples"], float)
        prior = np.asarray(priors.ln_prob(samples), float)
        n_calls = int(np.sum(res["ncall"]))
        hit_cap = kw["maxcall"] is not None and n_calls >= int(kw["maxcall"]) * len(runs)
        birth, nlive, run_id, how = dead_point_table(res, runs, bool(kw["dynamic"]))
        mcse = replicate_errors(res, priors.free_names, int(kw["mcse_replicates"]), seed,
                                run_id=run_id if len(runs) > 1 else None)
        method = (f"sd over {int(kw['mcse_replicates'])} simulated replicate runs (strands "
                  "resampled, volumes jittered: dynesty's resample_run + jitter_run in arrays)")
        logz, logzerr = float(res["logz"][-1]), float(res["logzerr"][-1])
        extra: dict[str, Any] = {}
        if len(runs) > 1:
            between = between_run_errors(runs, priors.free_names)
            mcse = {n: {k: max(mcse[n][k], between[n][k]) for k in mcse[n]} for n in mcse}
            method += (f", or the spread of the {len(runs)} independent runs / sqrt"
                       f"({len(runs)}) where larger")
            logz_k = [float(r["logz"][-1]) for r in runs]
            logzerr = max(logzerr, float(np.std(logz_k, ddof=1) / np.sqrt(len(runs))))
            extra = {"runs": len(runs), "logz_runs": logz_k}
        per_run = int(kw["nlive"]) // len(runs)
        dlogz_final = max(_remaining_dlogz(r, kw, per_run) for r in runs)
        verdict = nested_verdict(w, priors.free_names, stopped_by="maxcall" if hit_cap
                                 else "dlogz", dlogz_final=dlogz_final,
                                 dlogz_target=float(kw["dlogz"]),
                                 criteria={"ess_min": float(kw["ess_min"])},
                                 samples=samples, mcse=mcse)
        meta = {"wall_s": wall, "n_calls": n_calls,
                "nlive": int(kw["nlive"]), "dynamic": bool(kw["dynamic"]),
                "bound": kw["bound"], "sample": kw["sample"], "n_iter": int(res["niter"]),
                "efficiency": float(np.mean([r["eff"] for r in runs])), "resumed": restored,
                "converged": bool(verdict["converged"]), "convergence": verdict,
                "kish_ess": float(verdict["kish_ess"]), "mcse": mcse, "mcse_method": method,
                **extra}
        meta["logl_birth_from"] = how
        return Result(samples=samples, weights=w, log_likelihood=np.asarray(res["logl"], float),
                      log_prior=prior, param_names=priors.free_names, sampler="dynesty",
                      n_chains=1, logz=logz, logzerr=logzerr, seed=seed,
                      config_hash=config_hash, meta=meta, logl_birth=birth, nlive=nlive,
                      run_id=run_id)


def dead_point_table(res: Any, runs: list[Any],
                     dynamic: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Birth contour, live-point count and run id of every point of a (merged) dynesty run.

    Each of the K independent runs gets its birth contours (:func:`birth_contours`); the
    merged run is their union sorted by ln L (as ``dynesty.utils.merge_runs`` orders it), so
    its live-point count is the sum of the runs' counts. anesthetic's ``NestedSamples(logL=...,
    logL_birth=...)`` rebuilds the run from these alone.

    Parameters
    ----------
    res : dynesty Results
        The merged run (``runs[0]`` for a single run).
    runs : list of dynesty Results
        The independent runs, in run-id order.
    dynamic : bool
        True for ``DynamicNestedSampler`` runs.

    Returns
    -------
    logl_birth : ndarray, shape (n,)
        ln L of the contour each point was born in (-inf: drawn from the prior).
    nlive : ndarray of int, shape (n,)
        Live points when each point died, counted from the birth contours.
    run_id : ndarray of int, shape (n,)
    how : str
        ``"samples_it"`` (dynesty's record of the iteration that made each point) or
        ``"samples_n"`` (contours rebuilt from dynesty's live-point counts; dynamic runs).

    Raises
    ------
    RuntimeError
        If the merged run's points are not the runs' points sorted by ln L.
    """
    parts = [birth_contours(r, dynamic) for r in runs]
    logl = np.concatenate([np.asarray(r["logl"], float) for r in runs])
    order = np.argsort(logl, kind="stable")
    merged = np.asarray(res["logl"], float)
    x = np.concatenate([np.asarray(r["samples"], float) for r in runs])[order]
    if not (np.array_equal(logl[order], merged) and np.allclose(x, res["samples"])):
        raise RuntimeError("the merged dynesty run is not its runs sorted by ln L")
    birth = np.concatenate([b for b, _ in parts])[order]
    run_id = np.concatenate([np.full(len(b), k) for k, (b, _) in enumerate(parts)])[order]
    how = "samples_it" if all(h == "samples_it" for _, h in parts) else "samples_n"
    return birth, live_counts(merged, birth), run_id, how


def live_counts(logl: np.ndarray, logl_birth: np.ndarray) -> np.ndarray:
    """Live points when each point died: born below its ln L, not yet dead (sorted ``logl``)."""
    born = np.searchsorted(np.sort(logl_birth), logl, side="left")
    return (born - np.arange(logl.size)).astype(np.int64)


def _samples_n(res: Any) -> np.ndarray:
    """dynesty's live-point count at each point (a static run's is rebuilt from ``nlive``)."""
    if "samples_n" in res.keys():
        return np.asarray(res["samples_n"], np.int64)
    n, nlive, niter = len(res["logl"]), int(res["nlive"]), int(res["niter"])
    if n == niter + nlive:  # the final live points were added
        return np.minimum(np.arange(n, 0, -1), nlive).astype(np.int64)
    return np.full(n, nlive, np.int64)


def birth_contours(res: Any, dynamic: bool) -> tuple[np.ndarray, str]:
    """The birth contour of every point of one dynesty run, and where it came from.

    A static run records the iteration that made each point (``samples_it``: 0 for the first
    live points, drawn from the prior; i for the point that replaced the i-th dead point, born
    in that point's contour). Where that record does not reproduce dynesty's live-point
    counts (dynamic runs, whose batches start from their own contours), contours are rebuilt
    from the counts: at each death, as many points as the count grows by plus one are born
    in the contour just passed, the earliest-dying unborn points first. Either way the counts
    :func:`live_counts` gives equal dynesty's ``samples_n``.

    Returns
    -------
    logl_birth : ndarray, shape (n,)
    how : str
        ``"samples_it"`` or ``"samples_n"``.
    """
    logl = np.asarray(res["logl"], float)
    counts = _samples_n(res)
    if not dynamic and "samples_it" in res.keys():
        it = np.asarray(res["samples_it"], np.int64)
        birth = np.where(it > 0, logl[np.clip(it - 1, 0, None)], -np.inf)
        if np.all(birth < logl) and np.array_equal(live_counts(logl, birth), counts):
            return birth, "samples_it"
    new = np.diff(counts) + 1  # points born at each death after the first
    if counts.size and (np.any(new < 0) or counts[0] + new.sum() != counts.size):
        raise RuntimeError("dynesty's live-point counts do not describe one nested run")
    contour = np.concatenate([[-np.inf], logl[:-1]]) if logl.size else logl
    birth = np.repeat(contour, np.concatenate([[counts[0]], new]) if counts.size else [])
    return birth.astype(float), "samples_n"


def _remove_sub_runs(outdir: str | os.PathLike[str] | None) -> None:
    """Delete the checkpoints and finished sub-runs of an earlier multi-run fit."""
    if outdir is None:
        return
    for f in Path(outdir).glob("dynesty_run*.pkl"):
        f.unlink(missing_ok=True)


def between_run_errors(runs: list[Any], names: Any) -> dict[str, dict[str, float]]:
    """MC errors of the merged run from the spread of K independent runs (dynesty Results).

    See :func:`eorinfer.results.mcse.spread_mcse`: the merged run holds about K times each
    run's live points; the spread sees every source of error, correlated live points of a
    random walk included.
    """
    parts = []
    for r in runs:
        logwt = np.asarray(r["logwt"], float)
        parts.append((np.asarray(r["samples"], float), np.exp(logwt - np.max(logwt))))
    return spread_mcse(parts, names)


def replicate_errors(res: Any, names: Any, n_rep: int, seed: int,
                     run_id: np.ndarray | None = None,
                     jitter: bool = True) -> dict[str, dict[str, float]]:
    """MC errors of each parameter's mean, sd, 5 % and 95 % quantiles over replicate runs.

    Simulated replicates of the run (Higson et al. 2018): its strands resampled with
    replacement, then new prior volumes drawn, the procedure of dynesty's
    ``jitter_run(resample_run(res))`` done for all replicates at once in arrays
    (:func:`eorinfer.results.mcse.nested_replicate_weights`); it costs no likelihood call and
    about 0.1-0.3 ms per replicate for 10^4 dead points, against 15-300 ms for dynesty's loop
    (:func:`replicate_errors_dynesty`, kept as the reference; ``benchmarks/
    bench_replicate_cost.py``). A strand is one live point's thread *of one run*: the K runs
    of a merged fit share dynesty's ``samples_id`` labels, which dynesty's ``resample_run``
    would join into one strand (its replicates of a merged run then count 1 / K of the live
    points and shrink the volumes K times too fast).

    Parameters
    ----------
    res : dynesty Results
    names : sequence of str
        The free parameters, in the samples' column order.
    n_rep : int
        Replicates (>= 2).
    seed : int
        The run's seed; the replicates use their own stream derived from it.
    run_id : ndarray of int, shape (n,), optional
        The independent run each point of a merged run came from (:func:`dead_point_table`);
        None for a single run.
    jitter : bool
        Draw each replicate's prior volumes (dynesty's ``jitter_run``; the default) or use
        their expected values (``resample_run`` alone, the bootstrap of Higson et al. 2018).
        Measured (docs/inference.md, "Replicate cost"): on 2-d Gaussians the bootstrap alone
        is calibrated and the jittered errors are 1.2-1.6 times too large; on the peak +
        plateau toy with rwalk both are too small, the bootstrap alone 1.75-4.7 times.

    Returns
    -------
    dict
        ``name -> {statistic -> MC standard error}`` (:data:`eorinfer.results.mcse.STATISTICS`).
    """
    values = replicate_statistics(res, names, n_rep, seed, run_id, jitter)
    return {name: {k: float(np.std(v, ddof=1)) for k, v in per.items()}
            for name, per in values.items()}


def replicate_statistics(res: Any, names: Any, n_rep: int, seed: int,
                         run_id: np.ndarray | None = None,
                         jitter: bool = True) -> dict[str, dict[str, np.ndarray]]:
    """Each replicate's mean, sd, 5 % and 95 % quantiles (:func:`replicate_errors`).

    Returns
    -------
    dict
        ``name -> {statistic -> ndarray (n_rep,)}`` in parameter units.
    """
    if not _final_live_added(res):  # constant live count to the end: dynesty's own recipe
        return replicate_statistics_dynesty(res, names, n_rep, seed)
    rng = np.random.default_rng([int(seed), 0x6D637365])  # "mcse": apart from the run's stream
    logl = np.asarray(res["logl"], float)
    strand, lower, base = run_strands(res, run_id)
    x = np.asarray(res["samples"], float)
    logvol_init = float(res["logvol_init"]) if "logvol_init" in res.keys() else 0.0
    chunk = max(1, int(REPLICATE_CELLS // max(logl.size, 1)))
    values: dict[str, dict[str, list[np.ndarray]]] = {n: {k: [] for k in STATISTICS}
                                                      for n in names}
    for done in range(0, int(n_rep), chunk):
        w = nested_replicate_weights(logl, strand, lower, base, min(chunk, int(n_rep) - done),
                                     rng, logvol_init, jitter=jitter)
        for j, name in enumerate(names):
            for k, v in batch_statistics(x[:, j], w).items():
                values[name][k].append(v)
    return {name: {k: np.concatenate(v) for k, v in per.items()}
            for name, per in values.items()}


def run_strands(res: Any, run_id: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The strands of a dynesty run: each point's strand, each strand's start and group.

    A strand is the sequence of points one live point of one run passed through
    (``samples_id`` within each ``run_id``). It starts in the ln L contour of its batch
    (``batch_logl_bounds``; -inf for points drawn from the prior) and belongs to the baseline
    group when any of its points is in a batch started from the prior (dynesty's rule).

    Returns
    -------
    strand : ndarray of int, shape (n,)
    lower : ndarray, shape (S,)
        ln L contour each strand started in.
    base : ndarray of bool, shape (S,)
    """
    ids = np.asarray(res["samples_id"], np.int64)
    if run_id is not None:
        ids = np.asarray(run_id, np.int64) * (int(ids.max()) + 1) + ids
    _, first, strand = np.unique(ids, return_index=True, return_inverse=True)
    strand = strand.reshape(-1)
    keys = res.keys()
    if "samples_batch" in keys and "batch_logl_bounds" in keys:
        llmin = np.asarray(res["batch_logl_bounds"], float)[:, 0]
        point_min = llmin[np.asarray(res["samples_batch"], np.int64)]
        lower = point_min[first]  # the strand's lowest point (points sorted by ln L)
        base = np.zeros(first.size, bool)
        np.logical_or.at(base, strand, point_min == -np.inf)
        return strand, lower, base
    return strand, np.full(first.size, -np.inf), np.ones(first.size, bool)


def _final_live_added(res: Any) -> bool:
    """True unless a static run stopped without adding its final live points."""
    if "nlive" not in res.keys():  # dynamic or merged: dynesty adds them
        return True
    return len(res["logl"]) == int(res["niter"]) + int(res["nlive"])


def replicate_errors_dynesty(res: Any, names: Any, n_rep: int,
                             seed: int) -> dict[str, dict[str, float]]:
    """:func:`replicate_errors` by dynesty's own loop, one replicate at a time (the reference).

    Each replicate is ``dynesty.utils.jitter_run(resample_run(res))``; about 15-300 ms per
    replicate (it loops over the strands in Python). Right for a single run; on a merged run
    dynesty joins the runs' same-labelled strands (see :func:`replicate_errors`).
    """
    values = replicate_statistics_dynesty(res, names, n_rep, seed)
    return {name: {k: float(np.std(v, ddof=1)) for k, v in per.items()}
            for name, per in values.items()}


def replicate_statistics_dynesty(res: Any, names: Any, n_rep: int,
                                 seed: int) -> dict[str, dict[str, np.ndarray]]:
    """Each replicate's statistics from dynesty's ``jitter_run(resample_run(res))`` loop."""
    from dynesty import utils as dyfunc

    rng = np.random.default_rng([int(seed), 0x6D637365])
    reps: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    for _ in range(int(n_rep)):
        rep = dyfunc.jitter_run(dyfunc.resample_run(res, rstate=rng), rstate=rng)
        logwt = np.asarray(rep["logwt"], float)
        w = np.exp(logwt - np.max(logwt))
        x = np.asarray(rep["samples"], float)
        for j, name in enumerate(names):
            reps[name].append(point_statistics(x[:, j], w))
    return {name: {k: np.array([d[k] for d in r]) for k in STATISTICS}
            for name, r in reps.items()}


class _IterationEnd:
    """dynesty's ``print_func``: lets a held-back interrupt through, then prints progress.

    dynesty calls it right after each iteration, at the point where it writes its periodic
    checkpoint, so an interrupt raised here (:func:`~eorinfer.utils.interrupt.safe_point`)
    leaves the sampler exactly as a periodic checkpoint would: the generator's state and the
    proposal queue belong to finished iterations only, and the resumed run is bitwise the
    uninterrupted one. Not while the final live points are added (a static run's
    ``add_live_it``, a dynamic run's ``*ADDLIVE`` / ``BATCH_DONE`` states), where dynesty
    writes no checkpoint either: the interrupt waits for the next safe point.

    Parameters
    ----------
    sampler : dynesty sampler
    printer : callable or None
        The progress printer (dynesty's ``print_func`` signature), or None for none.
    """

    _UNSAFE_STATES = ("INBASEADDLIVE", "INBATCHADDLIVE", "BATCH_DONE")

    def __init__(self, sampler: Any, printer: Any) -> None:
        self.sampler = sampler
        self.printer = printer

    def __call__(self, results: Any, niter: int, ncall: int, **kwargs: Any) -> None:
        state = getattr(getattr(self.sampler, "internal_state", None), "name", None)
        if "add_live_it" not in kwargs and state not in self._UNSAFE_STATES:
            safe_point()
        if self.printer is not None:
            self.printer(results, niter, ncall, **kwargs)


def _printer(progress: bool, k: int, n_runs: int, sampler: Any) -> tuple[Any, Any]:
    """(tqdm bar to close or None, progress printer or None) for run ``k`` of ``n_runs``."""
    if not progress:
        return None, None
    if not progress_bars():  # a log: one line now and then, no bar
        label = "dynesty iterations" + (f" (run {k + 1}/{n_runs})" if n_runs > 1 else "")
        return None, ProgressLine(label).dynesty
    from dynesty.utils import get_print_func

    return get_print_func(None, True, initial=max(int(getattr(sampler, "it", 1)) - 1, 0))


def _mid_iteration_remark(path: os.PathLike[str] | str | None) -> str:
    """Why no checkpoint was written for an interrupt raised inside an iteration."""
    why = (f"dynesty stopped inside an iteration (none ended within {DEFER_MAX_S:g} s of the "
           "signal), so no checkpoint was written now (it would not resume exactly)")
    if path is not None and Path(path).is_file():
        return f"{why}: a resume continues from the last periodic checkpoint {path}"
    return f"{why}: a resume starts this sampler again"


def _save_on_interrupt(sampler: Any, path: os.PathLike[str] | str,
                       remarks: list[str]) -> os.PathLike[str] | str:
    """Checkpoint a sampler stopped by an interrupt (SIGINT/SIGTERM).

    An interrupt of the CLI is let through only where dynesty writes its periodic checkpoint
    (:class:`_IterationEnd`), so this is that checkpoint, written now. One raised elsewhere
    (a ``KeyboardInterrupt`` of a session that did not install
    :func:`~eorinfer.utils.interrupt.handle_termination`) can land while dynesty fills its
    queue of proposals: those counted but not made are dropped (``nqueue`` set to the queue's
    length) so that the restored sampler proposes afresh, a valid run but not bitwise the
    uninterrupted one, which is added to ``remarks``.
    """
    for s in (sampler, getattr(sampler, "sampler", None)):
        if s is not None and hasattr(s, "queue") and getattr(s, "nqueue", 0) != len(s.queue):
            s.nqueue = len(s.queue)
            if not remarks:
                remarks.append("dynesty was stopped inside an iteration: its checkpoint "
                               "resumes to a valid run, not bitwise the uninterrupted one")
    sampler.save(str(path))
    return path


def _remaining_dlogz(res: Any, kw: dict[str, Any], nlive: int) -> float:
    """The ln Z the final live points added: ln Z_total - ln Z_dead (static runs).

    It is the measured counterpart of dynesty's stopping estimate (which bounds it from
    above), so the verdict checks what the run did rather than restating its target. A dynamic
    run has no final live set; its verdict rests on the Kish ESS and NaN is returned.
    """
    logwt = np.asarray(res["logwt"], float)
    if kw["dynamic"] or logwt.size <= nlive:
        return float("nan") if kw["dynamic"] else float(kw["dlogz"])
    dead = float(np.logaddexp.reduce(logwt[:-nlive]))
    return float(np.asarray(res["logz"], float)[-1] - dead)
