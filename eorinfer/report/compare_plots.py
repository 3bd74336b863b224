"""Figures of a model comparison: ln B with its error per model, 21 cm posteriors overlaid.

The inputs are what :func:`eorinfer.pipeline.compare.compare_from_config` writes to
``compare.json``: ``rows`` (one per model, from ``compare_table``) and ``runs`` (one per
dynesty run, with the posterior mean and sd of every sampled 21 cm parameter). Every function
builds a :class:`matplotlib.figure.Figure` directly (no pyplot state); :func:`plot_compare`
saves both figures atomically as PNG.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.utils.io import atomic_write_with

#: Jeffreys' scale for |ln B|, the shaded bands of the evidence figure (nats)
JEFFREYS = ((1.0, "inconclusive"), (2.5, "weak"), (5.0, "moderate"))


def _as_dict(run: Any) -> dict[str, Any]:
    """A run of ``compare.json`` (a dict) or an :class:`EvidenceRun` (a dataclass) as a dict."""
    return asdict(run) if is_dataclass(run) and not isinstance(run, type) else dict(run)


def evidence_figure(rows: Sequence[Mapping[str, Any]], *, title: str = "") -> Any:
    """ln Bayes factor of every model against the reference, with its error bar.

    Parameters
    ----------
    rows : sequence of mapping
        The comparison table: ``model``, ``ln_bayes_vs_reference`` (nats), ``ln_bayes_err``
        (nats, the quadrature sum of both models' seed-mean errors), ``logz_mean`` (nats).
        The reference row sits at 0. Each point is labelled with its ln B, error and ln Z
        (the error bars of a few tenths of a nat are narrower than the markers on a scale of
        tens of nats).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One panel; models top to bottom in table order, Jeffreys' bands shaded grey. The
        error bars are the figure's only :class:`~matplotlib.container.ErrorbarContainer`.
    """
    from matplotlib.figure import Figure

    labels = [str(r["model"]) for r in rows]
    ln_b = np.array([float(r["ln_bayes_vs_reference"]) for r in rows])
    err = np.array([float(r["ln_bayes_err"]) for r in rows])
    y = -np.arange(len(rows), dtype=float)
    fig = Figure(figsize=(7.0, 0.5 * len(rows) + 1.6), layout="constrained")
    ax = fig.add_subplot()
    for width, _ in JEFFREYS:
        ax.axvspan(-width, width, color="0.5", alpha=0.12, lw=0)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.errorbar(ln_b, y, xerr=err, fmt="o", color="C0", capsize=4, label="ln B +- error")
    lo, hi = min(float(np.min(ln_b - err)), -5.0), max(float(np.max(ln_b + err)), 5.0)
    ax.set_xlim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    for yi, r, b, e in zip(y, rows, ln_b, err, strict=True):
        left = b <= 0.5 * (lo + hi)  # the label runs towards the middle of the axis
        ax.annotate(f"ln B = {b:+.2f} +- {e:.2f}, ln Z = {float(r['logz_mean']):.2f}", (b, yi),
                    xytext=(-4 if not left else 4, 7), textcoords="offset points", fontsize=7,
                    ha="left" if left else "right")
    ax.set_yticks(y, labels)
    ax.set_ylim(y.min() - 0.7, 0.7)
    ax.set_xlabel("ln B vs reference [nats] (> 0 favours the row's model)\ngrey, Jeffreys: "
                  + ", ".join(f"|ln B| < {w:g} {n}" for w, n in JEFFREYS), fontsize=8)
    ax.set_title(title or "evidence of each model against the reference")
    return fig


def _first_runs(runs: Sequence[Any]) -> dict[str, dict[str, Any]]:
    """The first run of each model at the configured prior width that sampled a 21 cm model."""
    first: dict[str, dict[str, Any]] = {}
    for run in map(_as_dict, runs):
        if float(run.get("width_factor", 1.0)) != 1.0 or not run.get("signal_mean"):
            continue
        first.setdefault(str(run["label"]), run)
    return first


def posterior_overlay_figure(runs: Sequence[Any], truths: Mapping[str, float] | None = None,
                             *, n_grid: int = 400) -> Any:
    """The 21 cm posteriors of the competing models, overlaid, one panel per parameter.

    Each curve is the normal density with the posterior mean and sd of that model's first
    seed (what ``compare.json`` stores per run): a summary of the posterior, not its shape.
    A model without the parameter (another 21 cm model, or ``none``) draws no curve there.

    Parameters
    ----------
    runs : sequence of mapping or EvidenceRun
        ``label``, ``width_factor``, ``signal_mean`` and ``signal_sd`` (parameter -> value,
        the parameter's own unit).
    truths : mapping of str -> float, optional
        Injected values, drawn as dashed vertical lines where a panel has one.
    n_grid : int
        Points per curve.

    Returns
    -------
    matplotlib.figure.Figure
        Panel titles are the parameter names; each curve's label is its model.
    """
    from matplotlib.figure import Figure

    first = _first_runs(runs)
    names = list(dict.fromkeys(p for r in first.values() for p in r["signal_mean"]))
    ncols = min(3, max(len(names), 1))
    nrows = max(1, -(-len(names) // ncols))
    fig = Figure(figsize=(3.4 * ncols, 2.6 * nrows + 0.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    colours = {label: f"C{i % 10}" for i, label in enumerate(first)}
    for ax, name in zip(axes, names, strict=False):
        for label, run in first.items():
            if name not in run["signal_mean"]:
                continue
            mu, sd = float(run["signal_mean"][name]), float(run["signal_sd"][name])
            if not (np.isfinite(mu) and np.isfinite(sd) and sd > 0):
                continue
            x = np.linspace(mu - 4 * sd, mu + 4 * sd, n_grid)
            ax.plot(x, np.exp(-0.5 * ((x - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi)),
                    color=colours[label], label=label)
        if truths is not None and name in truths:
            ax.axvline(float(truths[name]), color="k", ls="--", lw=0.8, label="injected")
        ax.set_title(name)
        ax.set_yticks([])
    for ax in axes[len(names):]:
        ax.set_axis_off()
    seen: dict[str, Any] = {}
    for ax in axes[:len(names)]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center",
                   ncols=min(4, len(seen)), fontsize=8)
    fig.suptitle("21 cm posteriors of the competing models (normal with each model's "
                 "posterior mean and sd, first seed)", fontsize=9)
    return fig


def plot_compare(compare_json: str | os.PathLike[str],
                 outdir: str | os.PathLike[str] | None = None,
                 truths: Mapping[str, float] | None = None) -> dict[str, Path]:
    """Draw ``compare_evidence.png`` and ``compare_posteriors.png`` from ``compare.json``.

    Parameters
    ----------
    compare_json : path
        The ``compare.json`` of a comparison.
    outdir : path, optional
        Folder of the figures (default: the folder of ``compare_json``).
    truths : mapping of str -> float, optional
        Injected 21 cm parameter values.

    Returns
    -------
    dict of str -> pathlib.Path
        ``evidence`` and ``posteriors``.
    """
    src = Path(compare_json)
    body = json.loads(src.read_text(encoding="utf-8"))
    out = Path(outdir) if outdir is not None else src.parent
    figs = {"evidence": evidence_figure(body["rows"]),
            "posteriors": posterior_overlay_figure(body["runs"], truths)}
    return {key: atomic_write_with(out / f"compare_{key}.png",
                                   lambda tmp, fig=fig: fig.savefig(tmp, format="png", dpi=110))
            for key, fig in figs.items()}
