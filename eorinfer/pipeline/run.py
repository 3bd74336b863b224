"""``eorinfer run``: design -> prune -> simulate -> inject -> fit -> report, resumable.

Each stage writes into the run folder (``chains/<name>/`` or ``--out``):

=========  ================================================================================
stage      outputs
=========  ================================================================================
design     ``design.nc`` (weights; designed now, or a copy of ``design.file``)
prune      ``design_pruned.nc`` (kept antennas, eta_max of the kept set)
simulate   ``spectrum_array.nc`` (station beam), ``spectrum_element.nc`` (single element)
inject     ``data.nc`` (spectrum + 21 cm signal + radiometer noise, with the truth)
fit        ``fit/`` (one netCDF per sampler, summary and sampler-comparison tables)
report     ``report.html`` (self-contained), ``report.md``, ``figures/*.png``
=========  ================================================================================

plus ``config_complete.toml`` (the resolved configuration and provenance) and
``stages.json`` (the ledger: see :mod:`eorinfer.pipeline.stages`). A rerun with the same
configuration resumes after the last finished stage; a different configuration in the same
folder is refused unless ``force``.

With ``likelihood.lst_bins`` = K >= 2 (an LST-resolved joint fit, which needs
``observation.lst_bins`` = K, checked before any stage) the spectra also hold the K LST bins
(``t_lst_k``), ``data.nc`` is the (lst, freq) cube with each bin's own noise and the fit is
the joint one (:mod:`eorinfer.inference.joint_lst`).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.config import (
    AnalysisConfig,
    check_same_config,
    config_to_dict,
    read_config_complete,
    write_config_complete,
)
from eorinfer.errors import ConfigError, InputError
from eorinfer.inference.fitter import detectability
from eorinfer.pipeline.stage_names import ALL_STAGES, MEASURED_STAGES
from eorinfer.pipeline.stages import Ledger, Stage, StageContext, StageOutput, run_stages
from eorinfer.products.design import DesignProduct
from eorinfer.utils.outdir import LOCK_NAME, OWNER_MARK, default_outdir, prepare_outdir
from eorinfer.utils.provenance import config_hash


def run_config_hash(cfg: AnalysisConfig) -> str:
    """Hash of the configuration that identifies a run.

    The file the configuration came from and ``run.stages`` (which stages to run, not what
    they compute) are left out, so that a run can be extended with later stages.
    """
    from eorinfer.config.pipeline import RunConfig

    body = config_to_dict(dataclasses.replace(cfg, source=None, run=RunConfig()))
    return config_hash(body)


def check_inputs(cfg: AnalysisConfig) -> None:
    """Fail early, naming the key, if a file the configuration references is missing.

    Also refuses an LST-resolved run (``likelihood.lst_bins`` = K >= 2) that cannot work
    (:func:`~eorinfer.pipeline.observed_data.check_lst_command`: the simulate stage must
    make K LST bins, ``observation.lst_bins`` = K), before any stage runs.

    Raises
    ------
    InputError
    ConfigError
    """
    from eorinfer.pipeline.observed_data import check_lst_command
    from eorinfer.sky.index_map import index_map_file

    refs = [("design.file", cfg.design.file), ("sky.map", cfg.sky.map),
            ("sky.index_map", index_map_file(cfg.sky.index_map)), ("beam.file", cfg.beam.file),
            ("array.positions_file", cfg.array.positions_file), ("data.file", cfg.data.file)]
    for key, value in refs:
        if value and not Path(value).is_file():
            raise InputError(f"{key} = {value!r}: no such file (the configuration references "
                             "it; fix the path or remove the key)")
    unknown = [s for s in cfg.run.stages if s not in ALL_STAGES]
    if unknown:
        raise ConfigError("run.stages", unknown[0], f"stage names among {', '.join(ALL_STAGES)}")
    check_lst_command(cfg, "eorinfer run", simulated=not cfg.data.file)


def station_config(cfg: AnalysisConfig) -> AnalysisConfig:
    """The configuration seen through the designed station beam (its design passed typed)."""
    return dataclasses.replace(cfg, beam=dataclasses.replace(cfg.beam, kind="station"))


def element_config(cfg: AnalysisConfig) -> AnalysisConfig:
    """The configuration seen through the single element alone."""
    return dataclasses.replace(cfg, beam=dataclasses.replace(cfg.beam, kind=cfg.beam.element))


def pruned_design(ctx: StageContext) -> DesignProduct:
    """The pruned design product of the run (``design_pruned.nc``)."""
    from eorinfer.products.design import read_design

    return read_design(ctx.path("design_pruned.nc"))


def fit_design(ctx: StageContext) -> DesignProduct | None:
    """The design the inference sees: the pruned one for a station beam, else None.

    A measured spectrum (``data.file``) is fitted with the configuration as it is.
    """
    if ctx.cfg.beam.kind == "station" and not ctx.cfg.data.file:
        return pruned_design(ctx)
    return None


# --------------------------------------------------------------------------- stages


def _stage_design(ctx: StageContext) -> StageOutput:
    from eorinfer.design.exact_noise import sensitivity_summary
    from eorinfer.pipeline.assemble_design import run_design
    from eorinfer.products.design import write_design

    cfg = ctx.cfg
    product = run_design(cfg, progress=ctx.verbose)  # reads and checks design.file when set
    source = str(cfg.design.file) if cfg.design.file else "designed"
    write_design(product, ctx.path("design.nc"), config_hash=ctx.config_hash)
    dev = np.asarray(product.max_dev_db if product.max_dev_db is not None else [np.nan])
    sens = sensitivity_summary(product, cfg.design.min_sky_efficiency,
                               cfg.design.max_weight_change)
    if "worst_channel_mhz" in sens:
        ctx.log(f"  design sensitivity, worst channel {sens['worst_channel_mhz']:g} MHz: sky "
                f"efficiency {sens['sky_efficiency_min']:.3g}, exact noise factor "
                f"{sens['noise_factor_at_worst']:.3g} (Appendix eta_max "
                f"{sens['eta_max_at_worst']:.3g})")
    for text in sens["warnings"]:
        ctx.log(f"  WARNING (design): {text}")
    return StageOutput(("design.nc",), {
        "sensitivity": sens,
        "source": source, "n_antennas": product.n_antennas, "optimizer": product.optimizer,
        "layout": product.layout, "size": product.size, "spacing_m": product.spacing_m,
        "max_dev_db_worst": float(np.nanmax(dev)) if np.any(np.isfinite(dev)) else None,
        "timings": product.timings})


def prune_summary(cfg: AnalysisConfig, product: DesignProduct) -> dict[str, Any]:
    """Numbers of a pruned design for the ledger and the report (eta_max, Delta_rel)."""
    from eorinfer.pipeline.assemble_noise import delta_rel_for

    eta = np.asarray(product.eta_max, float)
    freq = product.freq_mhz
    drel = delta_rel_for(cfg, eta)
    i_max = int(np.nanargmax(eta)) if np.any(np.isfinite(eta)) else 0
    exact = np.asarray(product.noise_factor, float)
    j_max = int(np.nanargmax(exact))
    return {"noise_factor_max": float(exact[j_max]),
            "freq_noise_factor_max_mhz": float(freq[j_max]),
            "delta_rel_exact_max": float(delta_rel_for(cfg, exact[j_max : j_max + 1])[0]),
            "n_kept": int(product.kept.sum()), "n_antennas": int(product.kept.size),
            "eta_max_first": float(eta[0]), "freq_first_mhz": float(freq[0]),
            "eta_max_max": float(eta[i_max]), "freq_eta_max_mhz": float(freq[i_max]),
            "delta_rel_max": float(drel[i_max]),
            "integration_days": cfg.observation.integration_days}


def _stage_prune(ctx: StageContext) -> StageOutput:
    from eorinfer.design.exact_noise import sensitivity_summary
    from eorinfer.pipeline.assemble_design import prune_design
    from eorinfer.products.design import read_design, write_design

    cfg = ctx.cfg
    pruned = prune_design(cfg, read_design(ctx.path("design.nc")))
    sens = sensitivity_summary(pruned.product, cfg.design.min_sky_efficiency,
                               cfg.design.max_weight_change)
    for text in sens["warnings"]:
        ctx.log(f"  WARNING (pruned design): {text}")
    write_design(pruned.product, ctx.path("design_pruned.nc"), config_hash=ctx.config_hash)
    return StageOutput(("design_pruned.nc",), {
        "sensitivity": sens, "strategy": pruned.strategy, "pruned_now": not pruned.reused,
        **prune_summary(cfg, pruned.product)})


def _stage_simulate(ctx: StageContext) -> StageOutput:
    from eorinfer.foreground.chromaticity import chromaticity_residuals
    from eorinfer.pipeline.assemble_simulate import simulate
    from eorinfer.products.spectrum import write_spectrum

    cfg = ctx.cfg
    arr_cfg = station_config(cfg)
    el_cfg = element_config(cfg)
    lst = f" and its {cfg.observation.lst_bins} LST bins" if cfg.observation.lst_bins else ""
    ctx.log(f"  simulating the 24 h spectrum{lst} through the station beam")
    arr = simulate(arr_cfg, progress=ctx.progress, design=pruned_design(ctx))
    write_spectrum(arr, ctx.path("spectrum_array.nc"), config_to_dict(arr_cfg))
    ctx.log(f"  simulating the 24 h spectrum{lst} through the single element "
            f"({cfg.beam.element})")
    el = simulate(el_cfg, progress=ctx.progress)
    write_spectrum(el, ctx.path("spectrum_element.nc"), config_to_dict(el_cfg))
    rms = chromaticity_residuals(arr.freq_mhz, {"element": el.t_ant_k, "array": arr.t_ant_k})
    return StageOutput(("spectrum_array.nc", "spectrum_element.nc"), {
        "sky": getattr(arr, "sky_label", ""), "sky_is_approximation":
        bool(getattr(arr, "is_approximation", False)),
        "residual_rms_k": {lab: {str(d): v for d, v in r.items()} for lab, r in rms.items()},
        "t_ant_first_k": float(arr.t_ant_k[0])})


def _stage_inject(ctx: StageContext) -> StageOutput:
    """Signal + radiometer noise on the simulated sky: ``data.nc``.

    With ``likelihood.lst_bins`` = K >= 2 the simulated spectrum's K LST bins (``t_lst_k``)
    each get the signal and their own noise (:func:`~eorinfer.pipeline.observed_data.
    mock_lst_data`, the exact per-LST noise of ``likelihood.lst_noise``); K = 0 and 1 inject
    into the 24 h average as before.
    """
    from eorinfer.pipeline.observed_data import mock_data, mock_lst_data
    from eorinfer.products.observed import write_observed_spectrum
    from eorinfer.products.spectrum import read_spectrum

    fcfg, design = ctx.cfg, fit_design(ctx)
    name = "spectrum_array.nc" if ctx.cfg.beam.kind == "station" else "spectrum_element.nc"
    if ctx.cfg.beam.kind not in ("station", ctx.cfg.beam.element):
        spec = None  # the fit's beam is neither spectrum of the simulate stage
    else:
        spec = read_spectrum(ctx.path(name))
    if spec is None:
        data: Any = mock_data(fcfg, design=design)
    elif fcfg.likelihood.lst_bins >= 2:  # K LST bins (observation.lst_bins = K: checked)
        data = mock_lst_data(fcfg, sky_k=spec.t_lst_k, freq_mhz=spec.freq_mhz, design=design,
                             sky_24_k=spec.t_ant_k, lst_hours=spec.lst_hours,
                             labels={"sky_label": spec.sky_label,
                                     "beam_label": spec.beam_label})
    else:
        data = mock_data(fcfg, sky_k=spec.t_ant_k, freq_mhz=spec.freq_mhz, design=design)
    write_observed_spectrum(data, ctx.path("data.nc"))
    return StageOutput(("data.nc",), inject_summary(data, ctx.cfg))


def inject_summary(data: Any, cfg: AnalysisConfig) -> dict[str, Any]:
    """The inject stage's numbers: noise, signal, truth and detectability.

    For K LST bins (``sigma_k`` of shape (K, n_freq)) the detectability of each bin is
    computed on its own sky and noise and combined: the bins' noise is independent and
    the signal shared, so SNR^2 adds over the bins (``snr_raw``, ``snr_after_foreground``);
    ``rms_after_foreground_mk`` is the rms over every bin, ``per_bin`` each bin's numbers.

    Parameters
    ----------
    data : ObservedSpectrum or LSTSpectra
    cfg : AnalysisConfig

    Returns
    -------
    dict
    """
    sigma = np.asarray(data.sigma_k, float)
    freq = np.asarray(data.freq_mhz, float)
    sig = np.asarray(data.meta.get("signal_mk", np.zeros(1)), float)
    det: dict[str, Any] = {}
    if "t_fg_k" in data.meta:
        fg = np.asarray(data.meta["t_fg_k"], float)
        if sigma.ndim == 1:
            det = detectability(freq, fg, 1e-3 * sig, sigma, cfg.foreground)
        else:
            det = _lst_detectability(freq, fg, 1e-3 * sig, sigma, cfg)
    out: dict[str, Any] = {
        "sigma_first_mk": float(sigma.flat[0] * 1e3), "sigma_min_mk": float(sigma.min() * 1e3),
        "signal_min_mk": float(sig.min()), "signal_min_freq_mhz":
        float(freq[int(np.argmin(sig))]) if sig.size == freq.size else float(freq[0]),
        "truth": {k: float(v) for k, v in (data.truth or {}).items()}, **det}
    if sigma.ndim == 2:
        out["lst_bins"] = int(sigma.shape[0])
        out["lst_hours"] = [float(h) for h in data.lst_hours]
    return out


def _lst_detectability(freq: np.ndarray, fg: np.ndarray, signal_k: np.ndarray,
                       sigma: np.ndarray, cfg: AnalysisConfig) -> dict[str, Any]:
    """:func:`detectability` of K bins (fg, sigma of shape (K, n_freq)), combined.

    One bin gives its own numbers unchanged; K >= 2 add SNR^2 over the bins and give the
    rms of the residual over every bin, with each bin's numbers in ``per_bin``.
    """
    rows = [detectability(freq, fg[k], signal_k, sigma[k], cfg.foreground)
            for k in range(sigma.shape[0])]
    if len(rows) == 1:
        return dict(rows[0])
    det: dict[str, Any] = {key: float(np.sqrt(sum(r[key] ** 2 for r in rows)))
                           for key in ("snr_raw", "snr_after_foreground")}
    det["rms_after_foreground_mk"] = float(np.sqrt(np.mean(
        [r["rms_after_foreground_mk"] ** 2 for r in rows])))
    det["per_bin"] = rows
    return det


def _stage_measured(ctx: StageContext) -> StageOutput:
    """The 'inject' stage of a measured spectrum: read, flag and write ``data.nc``."""
    from eorinfer.pipeline.measured_data import load_measured
    from eorinfer.products.observed import write_observed_spectrum

    data = load_measured(ctx.cfg, log=ctx.log)
    write_observed_spectrum(data, ctx.path("data.nc"))
    sigma = np.asarray(data.sigma_k, float)
    return StageOutput(("data.nc",), {
        "measured": True, "data_file": str(ctx.cfg.data.file), "n_channels":
        int(np.shape(data.t_k)[-1]), "n_flagged": int(data.meta.get("n_flagged", 0)),
        "freq_min_mhz": float(np.min(data.freq_mhz)), "freq_max_mhz":
        float(np.max(data.freq_mhz)), "noise_model": data.meta.get("noise_model"),
        "sigma_source": data.meta.get("sigma_source"), "sigma_min_mk": float(sigma.min() * 1e3),
        "sigma_first_mk": float(sigma[0] * 1e3)})


def _stage_fit(ctx: StageContext) -> StageOutput:
    from eorinfer.pipeline.fit import fit
    from eorinfer.pipeline.observed_data import read_spectrum_data

    fcfg, design = ctx.cfg, fit_design(ctx)
    outdir = ctx.path("fit")
    data = read_spectrum_data(ctx.path("data.nc"), fcfg, design=design)
    results = fit(fcfg, sampler=ctx.cfg.sampler.name, outdir=outdir, resume=True, data=data,
                  plots=ctx.plots, progress=ctx.progress and ctx.cfg.sampler.progress,
                  design=design)
    from eorinfer.results.edges import edge_lines

    problem_lines = edge_lines(results, fcfg.priors)
    for line in problem_lines:
        ctx.log(f"  {line}")
    outputs = [str(p.relative_to(ctx.outdir)) for p in sorted(outdir.glob("*.nc"))]
    summary: dict[str, Any] = {}
    for name, res in results.items():
        entry: dict[str, Any] = {"n_samples": int(np.shape(res.samples)[0])}
        if np.isfinite(res.logz):
            entry["logz"] = float(res.logz)
            entry["logzerr"] = float(res.logzerr)
        meta = dict(res.meta or {})
        for key in ("wall_s", "n_calls", "converged"):
            if key in meta:
                entry[key] = meta[key]
        summary[name] = entry
    import json

    vpath = outdir / "verdicts.json"
    ver = json.loads(vpath.read_text(encoding="utf-8")) if vpath.is_file() else {}
    for line in ver.get("lines", []):
        ctx.log("  " + line)
    return StageOutput(tuple(outputs), {"samplers": summary, "prior_edges": problem_lines,
                                        "verdict_lines": ver.get("lines", []),
                                        "converged": bool(ver.get("converged", False)),
                                        "agreement": (ver.get("agreement") or {}).get(
                                            "verdict")})


def _stage_report(ctx: StageContext) -> StageOutput:
    from eorinfer.pipeline.report import build_run_report

    files = build_run_report(ctx.outdir, ctx.cfg, ctx.summaries, log=ctx.log, plots=ctx.plots)
    return StageOutput(tuple(str(Path(f).relative_to(ctx.outdir)) for f in files), {})


STAGES: dict[str, Stage] = {
    "design": Stage("design", _stage_design, "antenna weights per channel (Eq. fobj)"),
    "prune": Stage("prune", _stage_prune, "redundant-baseline pruning and eta_max"),
    "simulate": Stage("simulate", _stage_simulate, "24 h drift-scan spectra, array and element"),
    "inject": Stage("inject", _stage_inject, "21 cm signal and radiometer noise injected"),
    "fit": Stage("fit", _stage_fit, "foreground + 21 cm fit with the samplers",
                 scratch=("fit",)),
    "report": Stage("report", _stage_report, "report.html / report.md with every figure",
                    always=True),
}


# --------------------------------------------------------------------------- driver


def prepare_run_folder(cfg: AnalysisConfig, outdir: Path, force: bool) -> None:
    """Refuse a folder holding a different run (unless ``force``), then stamp this one.

    With ``force`` the old ledger is dropped, so every stage runs again; old files are
    overwritten stage by stage (each atomically).
    """
    prepare_outdir(outdir, force=force, start_over=("stages.json", "config_complete.toml", "fit"),
                   check=lambda folder: _check_run_folder(cfg, folder))
    write_config_complete(dataclasses.replace(cfg, source=None), outdir,
                          extra={"command": "eorinfer run", "source": cfg.source or "built-in",
                                 "run_hash": run_config_hash(cfg)})


def _check_run_folder(cfg: AnalysisConfig, outdir: Path) -> None:
    """Raise unless ``outdir`` is empty or holds a run of this configuration."""
    if outdir.is_dir() and any(p.name not in (LOCK_NAME, OWNER_MARK) for p in outdir.iterdir()) \
            and not (outdir / "stages.json").is_file() \
            and not (outdir / "config_complete.toml").is_file() \
            and not (outdir / OWNER_MARK).is_file():  # marked: a folder eorinfer made
        raise InputError(f"output folder {str(outdir)!r} is not empty and holds no eorinfer run "
                         "(no stages.json); choose another --out, or --force to write into it")
    elif (outdir / "config_complete.toml").is_file():
        try:
            _, meta = read_config_complete(outdir)
        except (ValueError, UnicodeDecodeError) as exc:
            raise InputError(f"{str(outdir / 'config_complete.toml')!r} cannot be read ({exc}); "
                             "use --force to start the run again, or another --out") from exc
        old, new = meta.get("run_hash"), run_config_hash(cfg)
        if old is None:
            check_same_config(dataclasses.replace(cfg, source=None), outdir)
        elif old != new:
            raise ConfigError(str(outdir / "config_complete.toml"), old,
                              f"the configuration of this run (hash {new}): the folder holds "
                              "a run of another configuration; use another --out folder, or "
                              "--force to start over")


def run_pipeline(cfg: AnalysisConfig, outdir: str | os.PathLike[str] | None = None, *,
                 force: bool = False, progress: bool = True, verbose: bool = False,
                 log: Callable[[str], None] | None = None, plots: bool = True) -> dict[str, Any]:
    """Run (or resume) the end-to-end pipeline.

    Parameters
    ----------
    cfg : AnalysisConfig
        Resolved configuration; ``cfg.run.stages`` selects the stages.
    outdir : path, optional
        Run folder (default ``chains/<name>``).
    force : bool
        Start over in a folder that holds a run of another configuration.
    progress : bool
        Progress bars (on a terminal; periodic lines otherwise) and log lines on stderr.
    verbose : bool
        One line per designed channel.
    log : callable, optional
        Where log lines go (default: stderr when ``progress``).
    plots : bool
        Draw the figures of the fit and of the report (the report stage runs every time, so
        a later run with figures draws them).

    Returns
    -------
    dict
        ``outdir``, ``report`` (path of report.html, if made), ``stages`` (name -> wall s)
        and ``summaries`` (name -> summary dict).

    Raises
    ------
    InputError
        For a missing referenced file, a folder that cannot be written, a folder of another
        command, one in use by another process, or work that would not fit in memory.
    ConfigError
        For a folder holding another configuration's run (without ``force``).
    """
    from eorinfer.pipeline.preflight import check_run
    from eorinfer.utils.console import progress_log
    from eorinfer.utils.outdir import claim_outdir, release_lock

    if log is None:
        log = progress_log(progress)
    check_inputs(cfg)
    check_run(cfg, log=log)
    out = Path(outdir) if outdir is not None else default_outdir(cfg.name)
    claim_outdir(out, "run", log=log)  # checked, made and locked before any work
    try:
        prepare_run_folder(cfg, out, force)
        h = run_config_hash(cfg)
        ctx = StageContext(cfg=cfg, outdir=out, progress=progress, verbose=verbose, log=log,
                           plots=plots)
        stages = [STAGES[name] for name in cfg.run.stages]
        if cfg.data.file:
            log(f"measured spectrum {cfg.data.file}: stages design, prune and simulate do not "
                "apply; 'inject' reads the data")
            stages = [Stage("inject", _stage_measured, "measured spectrum read and flagged")
                      if s.name == "inject" else s for s in stages if s.name in MEASURED_STAGES]
        ledger = run_stages(stages, ctx, h, ledger=Ledger(out))
    finally:
        release_lock(out)
    report = out / "report.html"
    return {"outdir": str(out), "report": str(report) if report.is_file() else None,
            "stages": dict(ledger.timings()),
            "summaries": dict(ctx.summaries)}
