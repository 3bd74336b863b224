"""Figures of a fit: corner plots with the injected truths, the recovered-signal plot, residuals.

The recovered-signal plot follows the paper: the injected 21 cm signal against the posterior
band obtained (a) as T_obs - T_fg (the data minus the posterior foreground; it carries the
noise) and (b) as the 21 cm model evaluated on the posterior; a lower panel shows the median over
posterior draws of the data residual in units of sigma.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.utils.io import atomic_write_with


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def plot_corner(result: Any, path: str | os.PathLike[str],
                truth: Mapping[str, float] | None = None) -> Path:
    """Corner plot of a result with the injected values marked.

    Parameters
    ----------
    result : Result
    path : path
        PNG destination.
    truth : mapping, optional
        Injected values by parameter name.

    Returns
    -------
    pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import corner
    import matplotlib.pyplot as plt

    samples = np.array(result.samples)
    keep = [j for j in range(samples.shape[1]) if np.ptp(samples[:, j]) > 0]
    names = [result.param_names[j] for j in keep]
    truths = [float(truth[n]) if truth and n in truth else None for n in names]
    # parameters with a log-uniform prior are shown as log10
    pri = result.meta.get("resolved_priors") or {}
    labels = list(names)
    for k, (j, name) in enumerate(zip(keep, names, strict=True)):
        if pri.get(name, {}).get("dist") == "loguniform" and np.all(samples[:, j] > 0):
            samples[:, j] = np.log10(samples[:, j])
            labels[k] = f"log10 {name}"
            if truths[k] is not None and truths[k] > 0:
                truths[k] = float(np.log10(truths[k]))
    fig = corner.corner(samples[:, keep], weights=np.asarray(result.weights), labels=labels,
                        truths=truths, truth_color="tab:red", show_titles=True,
                        title_fmt=".3g", quantiles=[0.16, 0.5, 0.84], bins=30,
                        smooth=1.0 if result.is_weighted else None)
    fig.suptitle(f"{result.sampler} posterior", y=1.0)
    try:
        return _save(fig, path)
    finally:
        plt.close(fig)


def plot_recovery(draws: Mapping[str, Mapping[str, np.ndarray]], freq_mhz: np.ndarray,
                  path: str | os.PathLike[str], injected_mk: np.ndarray | None = None,
                  residual_sigma: np.ndarray | None = None) -> Path:
    """The recovered-signal figure.

    Parameters
    ----------
    draws : mapping sampler -> {"model_mk", "residual_mk"}
        Posterior draws, shape (n, n_freq) each (see
        :func:`eorinfer.inference.draws.posterior_signal_draws`).
    freq_mhz : ndarray, shape (n_freq,)
    path : path
    injected_mk : ndarray, shape (n_freq,), optional
        The input signal in mK.
    residual_sigma : ndarray, shape (n_freq,), optional
        (T_obs - T_model(posterior mean)) / sigma for the lower panel.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 6.5))
    ax, axr = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    colors = {"emcee": "tab:blue", "dynesty": "tab:orange"}
    for name, d in draws.items():
        c = colors.get(name, "tab:green")
        for key, style, label in (("residual_mk", 0.18, "T_obs - T_fg"),
                                  ("model_mk", 0.45, "21 cm model")):
            lo, mid, hi = np.percentile(np.asarray(d[key]), [2.5, 50, 97.5], axis=0)
            ax.fill_between(freq_mhz, lo, hi, color=c, alpha=style,
                            label=f"{name}: {label} (95%)")
            if key == "model_mk":
                ax.plot(freq_mhz, mid, color=c, lw=1)
    if injected_mk is not None:
        ax.plot(freq_mhz, injected_mk, "k--", lw=1.5, label="input signal")
    ax.set_ylabel("dT_b [mK]")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("recovered 21 cm signal")
    if residual_sigma is not None:
        axr.plot(freq_mhz, residual_sigma, ".-", color="0.3", lw=0.8)
        axr.axhline(0, color="k", lw=0.5)
    axr.set_ylabel("residual [sigma]")
    axr.set_xlabel("frequency [MHz]")
    fig.tight_layout()
    return _save(fig, path)


def write_fit_plots(results: Mapping[str, Any], problem: Any, outdir: str | os.PathLike[str]
                    ) -> list[Path]:
    """``corner_<sampler>.png`` for each result and ``recovery.png``.

    Parameters
    ----------
    results : mapping sampler -> Result
    problem : eorinfer.inference.build.Problem
    outdir : path

    Returns
    -------
    list of pathlib.Path
    """
    from eorinfer.inference.draws import posterior_signal_draws

    out = Path(outdir)
    truth = problem.data.truth or {}
    paths = [plot_corner(res, out / f"corner_{name}.png", truth)
             for name, res in results.items()]
    draws = {name: posterior_signal_draws(problem, res) for name, res in results.items()}
    injected = problem.data.meta.get("signal_mk")
    resid = _median_residual(problem, next(iter(draws.values())))
    paths.append(plot_recovery(draws, problem.data.freq_mhz, out / "recovery.png",
                               None if injected is None else np.asarray(injected, float), resid))
    if problem.data.meta.get("measured"):
        paths.extend(write_measured_outputs(results, problem, out))
    return paths


def write_measured_outputs(results: Mapping[str, Any], problem: Any,
                           outdir: str | os.PathLike[str]) -> list[Path]:
    """Measured-data mode: ``predictive_<sampler>.png`` and ``residuals.json``.

    ``residuals.json`` holds, per sampler, the residual rms (mK), chi^2, dof, chi^2/dof
    and the number of free parameters (see :mod:`eorinfer.inference.residuals`).
    """
    import json

    from eorinfer.inference.residuals import posterior_predictive
    from eorinfer.report.measured_plots import plot_predictive
    from eorinfer.utils.io import atomic_write_text

    out = Path(outdir)
    paths, body = [], {}
    for name, res in results.items():
        pp = posterior_predictive(problem, res)
        paths.append(plot_predictive(problem.data.freq_mhz, pp, out / f"predictive_{name}.png",
                                     problem.data.meta.get("flagged_mhz"), name))
        body[name] = {"rms_mk": pp["rms_k"] * 1e3, "chi2": pp["chi2"], "dof": pp["dof"],
                      "chi2_dof": pp["chi2_dof"], "k": pp["k"], "verdict": pp["verdict"],
                      "n_channels": int(np.size(problem.data.t_k)),
                      "n_flagged": int(problem.data.meta.get("n_flagged", 0))}
    paths.append(atomic_write_text(out / "residuals.json", json.dumps(body, indent=1) + "\n"))
    return paths


def _median_residual(problem: Any, draws: Mapping[str, np.ndarray]) -> np.ndarray:
    """Median over posterior draws of (T_obs - T_model) / sigma, shape (n_freq,)."""
    from eorinfer.inference.residuals import draw_sigma

    theta = np.asarray(draws["theta"])
    models = problem.sky_model(theta[:, :len(problem.sky_model.param_names)])
    return np.median((problem.data.t_k[None, :] - models) / draw_sigma(problem, theta), axis=0)


def _problem_from_run(fit_dir: Path) -> Any:
    from eorinfer.config import read_config_complete
    from eorinfer.inference.build import build_problem
    from eorinfer.inference.data import read_spectrum_data

    cfg, _ = read_config_complete(fit_dir / "config_complete.toml")
    data = read_spectrum_data(fit_dir / "observed.nc", cfg)
    return build_problem(cfg, data)


def fit_sampler_stems(fit_dir: str | os.PathLike[str]) -> list[str]:
    """The samplers' result stems of a fit folder (``<stem>.nc``), plug-ins included.

    Read from ``verdicts.json`` when the fit wrote one, else the built-in ``emcee`` /
    ``dynesty`` files present.
    """
    import json

    d = Path(fit_dir)
    ver = d / "verdicts.json"
    if ver.is_file():
        names = list(json.loads(ver.read_text(encoding="utf-8")).get("samplers", {}))
        return [n for n in names if (d / f"{n}.nc").is_file()]
    return [n for n in ("dynesty", "emcee") if (d / f"{n}.nc").is_file()]


def plot_corner_from_run(fit_dir: str | os.PathLike[str], sampler: str,
                         path: str | os.PathLike[str]) -> Path:
    """Corner plot of ``<fit_dir>/<sampler>.nc`` with the truths of ``observed.nc``."""
    from eorinfer.inference.data import read_spectrum_data
    from eorinfer.products.result_io import read_result

    d = Path(fit_dir)
    res = read_result(d / f"{sampler}.nc")
    truth = read_spectrum_data(d / "observed.nc", None).truth if (d / "observed.nc").is_file() \
        else None
    return plot_corner(res, path, truth)


def plot_recovery_from_run(fit_dir: str | os.PathLike[str], path: str | os.PathLike[str]
                           ) -> Path:
    """The recovered-signal plot of a finished fit folder."""
    from eorinfer.inference.draws import posterior_signal_draws
    from eorinfer.products.result_io import read_result

    d = Path(fit_dir)
    problem = _problem_from_run(d)
    results = {n: read_result(d / f"{n}.nc") for n in sorted(fit_sampler_stems(d))}
    draws = {n: posterior_signal_draws(problem, r) for n, r in results.items()}
    injected = problem.data.meta.get("signal_mk")
    resid = _median_residual(problem, next(iter(draws.values())))
    return plot_recovery(draws, problem.data.freq_mhz, path,
                         None if injected is None else np.asarray(injected, float), resid)
