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


#: Weighted quantiles that set each corner panel's axis range, and the margin added on both
#: sides as a fraction of their span; the range is then clipped to the prior's bounds.
CORNER_QUANTILES = (0.001, 0.999)
CORNER_MARGIN = 0.15


def corner_ranges(samples: np.ndarray, weights: np.ndarray,
                  bounds: list[tuple[float, float] | None]) -> list[tuple[float, float]]:
    """Axis range of each parameter: posterior quantiles widened by a margin, within the prior.

    Parameters
    ----------
    samples : ndarray, shape (n, p)
        In the plotted coordinates (log10 for log-uniform priors).
    weights : ndarray, shape (n,)
    bounds : list of (low, high) or None, length p
        The prior's support in the same coordinates (None: unbounded).

    Returns
    -------
    list of (low, high)
        The weighted ``CORNER_QUANTILES`` widened by ``CORNER_MARGIN`` of their span on each
        side and clipped to ``bounds``; never empty.
    """
    from eorinfer.results.mcse import weighted_quantile

    out = []
    for j, bound in enumerate(bounds):
        lo, hi = (float(v) for v in weighted_quantile(samples[:, j], weights, CORNER_QUANTILES))
        span = hi - lo if hi > lo else max(abs(lo), 1.0) * 1e-6
        lo, hi = lo - CORNER_MARGIN * span, hi + CORNER_MARGIN * span
        if bound is not None:
            lo, hi = max(lo, bound[0]), min(hi, bound[1])
        out.append((lo, hi))
    return out


def with_truths(ranges: list[tuple[float, float]], truths: list[float | None],
                bounds: list[tuple[float, float] | None]) -> list[tuple[float, float]]:
    """The ranges widened so that each injected value is inside, by 5 % of the new span.

    A posterior far from the injected value is the figure's message: the truth line must be
    on the axes. Still clipped to the prior's ``bounds``.
    """
    out = []
    for (lo, hi), t, bound in zip(ranges, truths, bounds, strict=True):
        if t is not None and np.isfinite(t) and not lo <= t <= hi:
            lo, hi = min(lo, t), max(hi, t)
            pad = 0.05 * (hi - lo)
            lo, hi = lo - pad, hi + pad
            if bound is not None:
                lo, hi = max(lo, bound[0]), min(hi, bound[1])
        out.append((lo, hi))
    return out


def _prior_bounds(prior: Mapping[str, Any] | None) -> tuple[float, float] | None:
    """(min, max) of a resolved prior with finite bounds, else None."""
    if not prior or "min" not in prior or "max" not in prior:
        return None
    lo, hi = float(prior["min"]), float(prior["max"])
    return (lo, hi) if np.isfinite(lo) and np.isfinite(hi) and hi > lo else None


def _axis_labels(result: Any, names: list[str]) -> dict[str, tuple[str, str]]:
    """name -> (LaTeX label, unit) as stored in the result files."""
    from eorinfer.products.result_io import param_labels

    return param_labels(names, result.meta.get("foreground_model"), result.meta)


def corner_figure(result: Any, truth: Mapping[str, float] | None = None) -> Any:
    """Corner plot of a result: ranges from the posterior, titles with units, the prior stated.

    Each parameter's axes span its weighted 0.1-99.9 % quantiles widened by 15 % on each side
    and clipped to the prior (``corner_ranges``), so a posterior much narrower than its prior
    fills its panels; the prior's range is written under each column. Log-uniform parameters
    are shown as log10. Titles carry the unit and are shrunk until none overlaps another.

    Parameters
    ----------
    result : Result
        ``meta["resolved_priors"]`` gives the priors (optional).
    truth : mapping, optional
        Injected values by parameter name, marked in red.

    Returns
    -------
    matplotlib.figure.Figure
        Axes in ``fig.axes`` row by row, K x K for the K parameters that vary.
    """
    import corner
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    samples = np.array(result.samples)
    weights = np.asarray(result.weights, float)
    keep = [j for j in range(samples.shape[1]) if np.ptp(samples[:, j]) > 0]
    names = [result.param_names[j] for j in keep]
    truths = [float(truth[n]) if truth and n in truth else None for n in names]
    pri = result.meta.get("resolved_priors") or {}
    tex = _axis_labels(result, names)
    labels, bounds, priors_text = [], [], []
    for k, (j, name) in enumerate(zip(keep, names, strict=True)):
        label, unit = tex[name]
        unit = "" if unit in ("", "1") else unit
        bound = _prior_bounds(pri.get(name))
        # in the parameter's own unit (the label's), log-uniform ones said so
        kind = ", log-uniform" if pri.get(name, {}).get("dist") == "loguniform" else ""
        priors_text.append("prior: unbounded" if bound is None else
                           f"prior: {bound[0]:.4g} to {bound[1]:.4g}{kind}")
        if pri.get(name, {}).get("dist") == "loguniform" and np.all(samples[:, j] > 0):
            samples[:, j] = np.log10(samples[:, j])
            label = rf"$\log_{{10}}$({label} / {unit})" if unit else rf"$\log_{{10}}$ {label}"
            bound = None if bound is None or bound[0] <= 0 else tuple(np.log10(bound))
            if truths[k] is not None:
                truths[k] = float(np.log10(truths[k])) if truths[k] > 0 else None
        else:
            label = f"{label} [{unit}]" if unit else label
        labels.append(label)
        bounds.append(bound)
    xs = samples[:, keep]
    n_par = len(keep)
    fig = Figure(figsize=(2.1 * n_par + 1.4, 2.1 * n_par + 1.4))
    FigureCanvasAgg(fig)  # a renderer to measure the titles with
    corner.corner(xs, weights=weights, labels=labels, truths=truths, truth_color="tab:red",
                  range=with_truths(corner_ranges(xs, weights, bounds), truths, bounds),
                  show_titles=True,
                  title_fmt=".3g", title_kwargs={"fontsize": 9}, label_kwargs={"fontsize": 9},
                  quantiles=[0.16, 0.5, 0.84], bins=30, fig=fig,
                  smooth=1.0 if result.is_weighted else None)
    axes = np.asarray(fig.axes).reshape(n_par, n_par)
    for ax, label, text in zip(axes[-1], labels, priors_text, strict=True):
        ax.set_xlabel(f"{label}\n{text}", fontsize=9)
    _make_room_for_titles(fig, [axes[i, i] for i in range(n_par)],
                          f"{result.sampler} posterior; axes: weighted 0.1-99.9 % quantiles "
                          "+ 15 %, widened to show the injected value (red), within the prior "
                          "(under each column)")
    return fig


def _make_room_for_titles(fig: Any, diagonal: list[Any], caption: str) -> None:
    """Shrink the panel titles until each fits its panel's width; ``caption`` above them all.

    A diagonal panel's title sits over the empty cell above it, centred on the panel, so a
    title no wider than its panel overlaps neither another title nor another panel.
    """
    width, height = fig.get_size_inches()
    extra = 0.5  # inches above the top row for the caption
    bottom, top = fig.subplotpars.bottom * height, fig.subplotpars.top * height
    fig.set_size_inches(width, height + extra)
    fig.subplots_adjust(bottom=bottom / (height + extra), top=top / (height + extra))
    renderer = fig.canvas.get_renderer()
    for ax in diagonal:
        for _ in range(8):
            box, panel = ax.title.get_window_extent(renderer), ax.get_window_extent(renderer)
            if box.width <= panel.width and box.x0 >= 0 and box.x1 <= fig.bbox.x1:
                break
            ax.title.set_fontsize(0.9 * ax.title.get_fontsize())
    fig.suptitle(caption, fontsize=9, y=1.0 - 0.15 / (height + extra), va="top", wrap=True)


def plot_corner(result: Any, path: str | os.PathLike[str],
                truth: Mapping[str, float] | None = None) -> Path:
    """Corner plot of a result with the injected values marked (:func:`corner_figure`).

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
    return _save(corner_figure(result, truth), path)


def recovery_figure(draws: Mapping[str, Mapping[str, np.ndarray]], freq_mhz: np.ndarray,
                    injected_mk: np.ndarray | None = None,
                    residual_sigma: np.ndarray | None = None) -> Any:
    """The recovered-signal figure, with the injected signal marked where there is one.

    Parameters
    ----------
    draws : mapping sampler -> {"model_mk", "residual_mk"}
        Posterior draws, shape (n, n_freq) each (see
        :func:`eorinfer.inference.draws.posterior_signal_draws`).
    freq_mhz : ndarray, shape (n_freq,)
    injected_mk : ndarray, shape (n_freq,), optional
        The injected signal in mK (mock data): a black dashed line labelled "injected signal",
        drawn over the bands.
    residual_sigma : ndarray, shape (n_freq,), optional
        (T_obs - T_model(posterior mean)) / sigma for the lower panel.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig.axes[0]`` the signal panel, ``fig.axes[1]`` the residuals.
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
        ax.plot(freq_mhz, injected_mk, "k--", lw=1.8, zorder=5, label="injected signal")
    ax.set_ylabel("dT_b [mK]")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("recovered 21 cm signal" + (" against the injected one (dashed)"
                                             if injected_mk is not None else ""))
    if residual_sigma is not None:
        axr.plot(freq_mhz, residual_sigma, ".-", color="0.3", lw=0.8)
        axr.axhline(0, color="k", lw=0.5)
    axr.set_ylabel("residual [sigma]")
    axr.set_xlabel("frequency [MHz]")
    fig.tight_layout()
    return fig


def plot_recovery(draws: Mapping[str, Mapping[str, np.ndarray]], freq_mhz: np.ndarray,
                  path: str | os.PathLike[str], injected_mk: np.ndarray | None = None,
                  residual_sigma: np.ndarray | None = None) -> Path:
    """Write :func:`recovery_figure` to ``path`` (PNG).

    Parameters
    ----------
    draws, freq_mhz, injected_mk, residual_sigma
        As :func:`recovery_figure`.
    path : path

    Returns
    -------
    pathlib.Path
    """
    return _save(recovery_figure(draws, freq_mhz, injected_mk, residual_sigma), path)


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
    from eorinfer.products.observed import read_observed_fields
    from eorinfer.products.result_io import read_result

    d = Path(fit_dir)
    res = read_result(d / f"{sampler}.nc")
    truth = read_observed_fields(d / "observed.nc")["truth"] if (d / "observed.nc").is_file() \
        else None
    return plot_corner(res, path, truth)


def plot_recovery_from_run(fit_dir: str | os.PathLike[str], path: str | os.PathLike[str],
                           problem: Any) -> Path:
    """The recovered-signal plot of a finished fit folder.

    ``problem`` is the fit's :class:`~eorinfer.inference.build.Problem` (rebuilt by the
    caller from the folder's ``config_complete.toml`` and ``observed.nc``).
    """
    from eorinfer.inference.draws import posterior_signal_draws
    from eorinfer.products.result_io import read_result

    d = Path(fit_dir)
    results = {n: read_result(d / f"{n}.nc") for n in sorted(fit_sampler_stems(d))}
    draws = {n: posterior_signal_draws(problem, r) for n, r in results.items()}
    injected = problem.data.meta.get("signal_mk")
    resid = _median_residual(problem, next(iter(draws.values())))
    return plot_recovery(draws, problem.data.freq_mhz, path,
                         None if injected is None else np.asarray(injected, float), resid)
