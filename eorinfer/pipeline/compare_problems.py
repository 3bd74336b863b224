"""Bayes factors between Python-built problems: ``eorinfer compare`` for objects.

:func:`compare_problems` takes problems a user built (``eorinfer.Problem.from_objects``, a
plug-in's model, ``Problem.from_config``), all on one spectrum, runs an evidence sampler on
each once per seed, and returns the table of ``eorinfer compare``
(:func:`eorinfer.pipeline.compare_stats.compare_table`): the seed-mean ln Z, its run-to-run
error (the larger of the seed scatter / sqrt(n) and the sampler's own error), ln B against a
reference with its error and Jeffreys' verdict, BIC / AIC from the maximum of the full
likelihood (foreground coefficients free) and the residual rms. Fewer than 3 seeds is flagged
(``few_seeds``) as in the configured grid. Unlike ``eorinfer compare``, no prior-width reruns
are made (the problems are the user's objects): every row says ``prior_sensitive = None``,
"not checked".
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.errors import ConfigError
from eorinfer.inference.build import Problem
from eorinfer.pipeline.compare_stats import EvidenceRun, ModelSpec, compare_table

FILE = "compare_problems.json"
"""The one file :func:`compare_problems` writes in its ``outdir``."""


def _check_problems(problems: Mapping[str, Problem], reference: str | None) -> str:
    """Validate the mapping and return the reference label."""
    if not isinstance(problems, Mapping) or len(problems) < 2:
        raise ConfigError("problems", type(problems).__name__ if not isinstance(
            problems, Mapping) else len(problems), "a mapping of at least two labels to "
            "Problems")
    for label, p in problems.items():
        if not isinstance(p, Problem):
            raise ConfigError(f"problems[{label!r}]", type(p).__name__, "an eorinfer.Problem")
        if getattr(p.likelihood, "profile", False):
            raise ConfigError(f"problems[{label!r}]", "a profile likelihood (maxsmooth)",
                              "a problem with a marginal likelihood: a profile's ln Z is not "
                              "an evidence")
    digests = {label: p.fingerprint()["data_digest"] for label, p in problems.items()}
    first = next(iter(digests.values()))
    other = [label for label, d in digests.items() if d != first]
    if other:
        raise ConfigError(f"problems[{other[0]!r}]", "another spectrum",
                          "problems fitted to the same spectrum (a Bayes factor compares "
                          "models of one data set)")
    ref = next(iter(problems)) if reference is None else reference
    if ref not in problems:
        raise ConfigError("reference", ref, f"one of {list(problems)}")
    return ref


def _full_problem(problem: Problem) -> Problem | None:
    """The problem with its foreground coefficients free (None where there is no sigma)."""
    if not problem.marginalised:
        return problem
    sigma = getattr(problem.likelihood, "sigma_k", None)
    if sigma is None:
        return None
    sky = problem.sky_model
    fg_pri = list(problem.fg_priors)  # the regions family's amplitudes, then its sampled indices
    fg_pri += [problem.priors.priors[n] for n in sky.foreground.param_names[len(fg_pri):]]
    return Problem.from_objects(problem.data, sky.foreground, sky.signal,
                                priors={n: problem.priors.priors[n] for n in sky.signal_names},
                                foreground_priors=fg_pri, sigma_k=sigma, marginalise=False)


def _run(problem: Problem, label: str, seed: int, sampler: str,
         settings: Mapping[str, Any]) -> EvidenceRun:
    """One evidence run of one problem, with its maximum full likelihood."""
    from eorinfer.inference.fitter import max_full_loglike
    from eorinfer.samplers.factory import sample

    k = problem.priors.ndim + (len(problem.fg_priors) if problem.marginalised else 0)
    n = int(np.size(problem.data.freq_mhz))
    t0 = time.perf_counter()
    if problem.priors.ndim == 0:  # nothing to sample: Z is the marginal likelihood itself
        logz = float(problem.likelihood.log_likelihood(problem.priors.full(np.zeros(0))))
        logzerr, best, moments = 0.0, np.zeros(0), (None, None)
    else:
        res = sample(problem, sampler, seed=seed, **dict(settings))
        logz, logzerr = float(res.logz), float(res.logzerr)
        if not (np.isfinite(logz) and np.isfinite(logzerr)):
            raise ConfigError("sampler", sampler, "an evidence sampler (its runs return ln Z "
                              "and its error), e.g. dynesty, ultranest or nautilus")
        best = np.asarray(res.samples)[int(np.argmax(res.log_likelihood))]
        moments = (dict(zip(res.param_names, res.mean().tolist(), strict=True)),
                   dict(zip(res.param_names, res.std().tolist(), strict=True)))
    full = _full_problem(problem)
    max_logl, rms = float("nan"), float("nan")
    if full is not None:
        max_logl, theta = max_full_loglike(full, problem, best, return_theta=True)
        model = problem.sky_model(theta[:len(problem.sky_model.param_names)])
        rms = 1e3 * float(np.sqrt(np.mean((problem.data.t_k - model) ** 2)))
    return EvidenceRun(label, int(seed), logz, logzerr, float(max_logl), int(k), n,
                       time.perf_counter() - t0, rms_mk=rms, signal_mean=moments[0],
                       signal_sd=moments[1])


def compare_problems(problems: Mapping[str, Problem], *, reference: str | None = None,
                     sampler: str = "dynesty", seeds: Sequence[int] = (1, 2, 3),
                     settings: Mapping[str, Any] | None = None,
                     outdir: str | os.PathLike[str] | None = None,
                     progress: bool = False) -> dict[str, Any]:
    """Bayes factors between problems on one spectrum (the table of ``eorinfer compare``).

    Parameters
    ----------
    problems : mapping of str -> Problem
        Label -> problem; at least two, all on the same spectrum (their fingerprints'
        ``data_digest`` equal), none with a profile likelihood.
    reference : str, optional
        The label ln B is quoted against (default: the first).
    sampler : str
        An evidence sampler: ``"dynesty"``, ``"ultranest"``, ``"nautilus"`` or a plug-in
        whose runs return ln Z and its error.
    seeds : sequence of int
        One run per problem and seed (at least 3 for an honest run-to-run error).
    settings : mapping, optional
        The sampler's settings (keywords of :func:`eorinfer.sample`, e.g. ``{"nlive": 200}``).
    outdir : path, optional
        Write the table to ``<outdir>/compare_problems.json`` (atomically; the folder is
        created if needed and nothing else in it is touched).
    progress : bool
        One line per run on stderr.

    Returns
    -------
    dict
        ``rows`` (one per problem, in the mapping's order; see
        :func:`eorinfer.pipeline.compare_stats.compare_table`), ``runs`` (every run's ln Z,
        error and wall time), ``reference``, ``sampler``, ``seeds``, ``fingerprints`` and
        ``file`` (the JSON written, or None).

    Raises
    ------
    ConfigError
        Fewer than two problems, another spectrum, a profile likelihood, an unknown
        reference, no seed, or a sampler that gives no evidence.
    """
    ref = _check_problems(problems, reference)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ConfigError("seeds", [], "at least one seed (3 or more for the error)")
    specs = [ModelSpec(label, p.fingerprint()["signal"], int(p.sky_model.foreground.degree),
                       "reference" if label == ref else "signal")
             for label, p in problems.items()]
    specs.sort(key=lambda s: s.label != ref)  # the reference first, as in the grid
    runs = []
    for spec in specs:
        for seed in seeds:
            r = _run(problems[spec.label], spec.label, seed, sampler, settings or {})
            runs.append(r)
            if progress:
                import sys

                print(f"  {spec.label}, seed {seed}: ln Z = {r.logz:.2f} +- {r.logzerr:.2f} "
                      f"({r.wall_s:.1f} s)", file=sys.stderr, flush=True)
    rows = compare_table(runs, specs, ref)
    for row in rows:  # no prior-width reruns here: say so rather than report "not sensitive"
        row["prior_sensitive"] = None
        row["prior_sensitivity"] = ("not checked: rebuild the problems with wider / narrower "
                                    "foreground priors and compare again")
    order = {label: i for i, label in enumerate(problems)}
    rows.sort(key=lambda row: order[row["model"]])
    out: dict[str, Any] = {
        "rows": rows, "reference": ref, "sampler": sampler, "seeds": seeds,
        "runs": [{"label": r.label, "seed": r.seed, "logz": r.logz, "logzerr": r.logzerr,
                  "wall_s": r.wall_s} for r in runs],
        "fingerprints": {label: p.fingerprint() for label, p in problems.items()},
        "file": None}
    if outdir is not None:
        out["file"] = str(_write(out, Path(outdir)))
    return out


def _write(result: Mapping[str, Any], outdir: Path) -> Path:
    """``compare_problems.json`` in ``outdir`` (atomic, with the package version)."""
    import json

    from eorinfer.utils.io import atomic_write_text
    from eorinfer.utils.jsonable import jsonable
    from eorinfer.utils.provenance import provenance

    outdir.mkdir(parents=True, exist_ok=True)
    body = {**jsonable({k: v for k, v in result.items() if k != "file"}),
            "provenance": provenance()}
    return atomic_write_text(outdir / FILE, json.dumps(body, indent=1, allow_nan=False) + "\n")
