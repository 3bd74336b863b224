"""The run report: every figure and table of an ``eorinfer run`` folder in one page.

:func:`build_run_report` reads the products of the stages (``design.nc``,
``design_pruned.nc``, the spectra, ``data.nc``, ``fit/``, and, when present, ``compare/``,
``sbc/`` and ``tolerance/``), draws the figures into ``figures/`` and writes
``report.html`` (figures embedded, readable offline) and ``report.md`` (figures linked).
Figures are drawn by the plotting modules of :mod:`eorinfer.report`; a figure that cannot be
drawn is listed in the report as missing with the reason, never silently dropped. The
report's first section, the verdicts, comes from :mod:`eorinfer.pipeline.report_verdicts`.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.pipeline.report_verdicts import verdict_sections
from eorinfer.report.html import Code, FigureRef, Section, Table, Text, write_report

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig

#: Figures every complete run report carries (key: caption).
REQUIRED_FIGURES = {
    "weights": "antenna weights on the grid at four channels",
    "beam_profiles": "E- and H-plane profiles of the designed station beam (dB)",
    "eta_max": "noise factors of the kept antennas: eta_max(nu) (Appendix approximation), the "
               "exact noise factor and the sky efficiency epsilon(nu)",
    "layout": "pruned layout: kept and removed antennas",
    "chromaticity": "degree-3 and degree-7 log-polynomial residuals, single element against "
                    "the array, same sky",
    "corner": "posterior corner plot with the injected values",
    "recovery": "recovered 21 cm signal against the injected one",
    "stage_times": "wall time of every stage",
}


def _rel(path: Path, base: Path) -> str:
    return str(Path(os.path.relpath(path, base))).replace(os.sep, "/")


def _read_csv(path: Path) -> tuple[tuple[str, ...], tuple[tuple[Any, ...], ...]] | None:
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return None

    def num(v: str) -> Any:
        try:
            return float(v) if any(c in v for c in ".eE") else int(v)
        except ValueError:
            return v
    return tuple(rows[0]), tuple(tuple(num(v) for v in r) for r in rows[1:])


class _Figures:
    """Draws figures into ``figures/``, recording failures instead of raising."""

    def __init__(self, run_dir: Path, log: Callable[[str], None], draw: bool = True) -> None:
        self.run_dir = run_dir
        self.draw = draw
        self.fig_dir = run_dir / "figures"
        self.fig_dir.mkdir(parents=True, exist_ok=True)
        self.missing: dict[str, str] = {}
        self.files: list[Path] = []
        self.drawn: dict[str, str] = {}
        self.log = log

    def make(self, key: str, draw: Callable[[Path], Any], caption: str = "") -> FigureRef:
        path = self.fig_dir / f"{key}.png"
        text = caption or REQUIRED_FIGURES.get(key, "")
        if not self.draw:
            self.missing[key] = "not drawn (--no-plots)"
            return FigureRef(key, _rel(path, self.run_dir), f"{text} -- NOT DRAWN: --no-plots")
        try:
            out = draw(path)
            out = Path(out) if isinstance(out, str | os.PathLike) else path
            if not out.is_file():
                raise FileNotFoundError(f"{out} was not written")
            self.files.append(out)
            self.drawn[key] = _rel(out, self.run_dir)
            return FigureRef(key, _rel(out, self.run_dir), text)
        except Exception as exc:  # noqa: BLE001 - one figure must not sink the report
            self.missing[key] = f"{type(exc).__name__}: {exc}"
            self.log(f"  figure {key!r} not drawn: {self.missing[key]}")
            return FigureRef(key, _rel(path, self.run_dir),
                             f"{text} -- NOT DRAWN: {self.missing[key]}")


def _design_section(run_dir: Path, cfg: AnalysisConfig, sums: dict[str, Any],
                    figs: _Figures) -> Section:
    from eorinfer.products.design import read_design

    blocks: list[Any] = []
    path = run_dir / "design_pruned.nc"
    if not path.is_file():
        path = run_dir / "design.nc"
    if not path.is_file():
        return Section("Array design", (Text("No design in this run."),))
    product = read_design(path)
    from eorinfer.report import design_plots

    def save(fig: Any, p: Path) -> Path:
        from eorinfer.utils.io import atomic_write_with

        return atomic_write_with(p, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))

    def weights(p: Path) -> Any:
        return save(design_plots.plot_weight_maps(product), p)

    def profiles(p: Path) -> Any:
        from eorinfer.pipeline.assemble_design import element_beam

        theta_b = cfg.design.theta_b_deg if cfg.design.target == "gaussian" else None
        return save(design_plots.plot_beam_profiles(product, element_beam(cfg),
                                                    theta_b_deg=theta_b), p)

    def eta(p: Path) -> Any:
        return save(design_plots.plot_eta_max(product), p)

    def layout(p: Path) -> Any:
        if product.p is not None and product.q is not None:
            from eorinfer.report.pruning_plots import save_pruning_figure

            return save_pruning_figure(p, product.p, product.q, product.kept,
                                       title=f"{int(np.sum(product.kept))} of "
                                             f"{product.n_antennas} antennas kept")
        return save(design_plots.plot_layout(product), p)

    pr = sums.get("prune", {})
    de = sums.get("design", {})
    rows = [("layout", f"{de.get('layout', product.layout)} s = {product.size}, "
                       f"d = {product.spacing_m} m"),
            ("optimiser", de.get("optimizer", product.optimizer)),
            ("design source", de.get("source", "")),
            ("antennas (full / kept)", f"{product.n_antennas} / {int(np.sum(product.kept))}"),
            ("pruning strategy", pr.get("strategy", "")),
            ("eta_max at the first channel",
             f"{pr.get('eta_max_first', float('nan')):.3f} at {pr.get('freq_first_mhz', 0):.0f} "
             "MHz"),
            ("largest eta_max", f"{pr.get('eta_max_max', float('nan')):.3f} at "
                                f"{pr.get('freq_eta_max_mhz', 0):.0f} MHz"),
            ("Delta_rel (largest eta_max)",
             f"{pr.get('delta_rel_max', float('nan')):.3g} for "
             f"{pr.get('integration_days', '?')} days, {cfg.freqs.step_mhz} MHz channels"),
            ("worst deviation from target outside the main lobe",
             f"{de.get('max_dev_db_worst')} dB")]
    sens = pr.get("sensitivity") or de.get("sensitivity") or {}
    if "worst_channel_mhz" in sens:
        rows += [("sky efficiency epsilon, worst channel",
                  f"{sens['sky_efficiency_min']:.3g} at {sens['worst_channel_mhz']:g} MHz "
                  f"(threshold {sens['min_sky_efficiency']:g})"),
                 ("exact noise factor (largest) vs Appendix eta_max",
                  f"{sens['noise_factor_max']:.3g} at {sens['noise_factor_max_mhz']:g} MHz vs "
                  f"{sens['eta_max_max']:.3g}"),
                 ("Delta_rel, exact (largest)",
                  f"{pr.get('delta_rel_exact_max', float('nan')):.3g}")]
    if "weight_change_max" in sens:
        rows.append(("largest channel-to-channel weight change",
                     f"{sens['weight_change_max']:.3g} at {sens['weight_change_max_mhz']:g} MHz "
                     f"(bound {sens['max_weight_change']:g})"))
    blocks.append(Table(("quantity", "value"), tuple(rows)))
    for text in sens.get("warnings", ()):
        blocks.append(Text(f"WARNING: {text}"))
    blocks.append(figs.make("weights", weights))
    blocks.append(figs.make("beam_profiles", profiles))
    blocks.append(figs.make("eta_max", eta))
    blocks.append(figs.make("layout", layout))
    return Section("Array design", tuple(blocks))


def _chromaticity_section(run_dir: Path, sums: dict[str, Any], figs: _Figures) -> Section:
    from eorinfer.products.spectrum import read_spectrum
    from eorinfer.report.pipeline_plots import plot_chromaticity

    arr_p, el_p = run_dir / "spectrum_array.nc", run_dir / "spectrum_element.nc"
    if not (arr_p.is_file() and el_p.is_file()):
        return Section("Chromaticity", (Text("No simulated spectra in this run."),))
    arr, el = read_spectrum(arr_p), read_spectrum(el_p)

    def draw(p: Path) -> Any:
        return plot_chromaticity(arr.freq_mhz, {"single element": el.t_ant_k,
                                                "array": arr.t_ant_k}, p)

    rms = sums.get("simulate", {}).get("residual_rms_k", {})
    rows = tuple((lab, *(rms.get(lab, {}).get(d, float("nan")) * 1e3 for d in ("3", "7")))
                 for lab in ("element", "array"))
    sky = sums.get("simulate", {}).get("sky", "")
    note = " The sky is the built-in analytic approximation, not a survey map." if \
        sums.get("simulate", {}).get("sky_is_approximation") else ""
    return Section("Chromaticity (the paper's residual figure)", (
        Text(f"24 h drift-scan spectra on the same sky ({sky}) through the single element and "
             f"through the designed array; rms of the residual after a degree-n fit in "
             f"(ln nu, ln T).{note}"),
        Table(("beam", "degree 3 rms [mK]", "degree 7 rms [mK]"), rows),
        figs.make("chromaticity", draw)))


def _inference_section(run_dir: Path, cfg: AnalysisConfig, sums: dict[str, Any], figs: _Figures
                       ) -> list[Section]:
    fit_dir = run_dir / "fit"
    if not fit_dir.is_dir():
        return [Section("Inference", (Text("No fit in this run."),))]
    blocks: list[Any] = []
    inj = sums.get("inject", {})
    measured = bool(inj.get("measured"))
    if measured:
        blocks.extend(_measured_blocks(fit_dir, cfg, inj, figs))
    elif inj:
        blocks.append(Text(f"Injected signal: {cfg.signal.model} model; noise sigma "
                           f"{inj.get('sigma_min_mk', float('nan')):.3g} to "
                           f"{inj.get('sigma_first_mk', float('nan')):.3g} mK "
                           f"(radiometer equation, {cfg.observation.integration_days} days)."))
        if "snr_after_foreground" in inj:
            blocks.append(Text(
                f"Detectability: the injected signal has S/N {inj['snr_raw']:.1f} in this "
                f"noise; after projecting out the {cfg.foreground.model} degree-"
                f"{cfg.foreground.degree} foreground (linearised at the sky spectrum) S/N "
                f"{inj['snr_after_foreground']:.2f} is left ({inj['rms_after_foreground_mk']:.3g}"
                " mK rms). Below S/N of a few, no fit can recover the signal or prefer it in a "
                "Bayes factor, whatever the sampler."))
    edges = sums.get("fit", {}).get("prior_edges") or []
    blocks.append(Text("Prior edges: " + ("; ".join(edges) if edges else
                       "no posterior piles up at the edge of its prior.")))
    from eorinfer.report.inference_plots import fit_sampler_stems

    samplers = sorted(fit_sampler_stems(fit_dir))
    for i, name in enumerate(samplers):
        existing = fit_dir / f"corner_{name}.png"
        key = "corner" if i == 0 else f"corner_{name}"

        def corner(p: Path, name: str = name, existing: Path = existing) -> Any:
            if existing.is_file():
                return existing
            from eorinfer.report.inference_plots import plot_corner_from_run

            return plot_corner_from_run(fit_dir, name, p)
        blocks.append(figs.make(key, corner, f"posterior of the {name} run" + (
            "" if measured else " with the injected values")))
    recovery = fit_dir / "recovery.png"

    def rec(p: Path) -> Any:
        if recovery.is_file():
            return recovery
        from eorinfer.pipeline.problem import problem_from_run
        from eorinfer.report.inference_plots import plot_recovery_from_run

        return plot_recovery_from_run(fit_dir, p, problem_from_run(fit_dir))
    blocks.append(figs.make("recovery", rec, "recovered 21 cm signal: posterior band of the "
                            "model and of T_obs - T_fg (no injected signal: measured data)"
                            if measured else ""))
    for fname, title in (("summary.csv", "posterior summary"),
                         ("comparison.csv", "sampler comparison (emcee against dynesty)")):
        tab = _read_csv(fit_dir / fname)
        if tab is not None:
            blocks.append(Table(tab[0], tab[1], caption=title))
        else:
            blocks.append(Text(f"{title}: no {fname} in fit/."))
    fit_sum = sums.get("fit", {}).get("samplers", {})
    if fit_sum:
        rows = tuple((n, e.get("n_samples"), e.get("logz"), e.get("logzerr"), e.get("wall_s"),
                      e.get("n_calls")) for n, e in fit_sum.items())
        blocks.append(Table(("sampler", "samples", "ln Z", "ln Z error", "wall [s]",
                             "likelihood calls"), rows, caption="sampler runs"))
    return [Section("Inference", tuple(blocks))]


def _measured_blocks(fit_dir: Path, cfg: AnalysisConfig, inj: dict[str, Any], figs: _Figures
                     ) -> list[Any]:
    """Measured-data mode: the data, the residuals (rms, chi^2/dof), the predictive band."""
    blocks: list[Any] = [Text(
        f"Measured spectrum {inj.get('data_file')}: {inj.get('n_channels')} channels "
        f"({inj.get('freq_min_mhz', float('nan')):.2f}-{inj.get('freq_max_mhz', float('nan')):.2f}"
        f" MHz) enter the likelihood, {inj.get('n_flagged')} flagged channels do not. No "
        f"signal was injected and there are no true values. Noise: {inj.get('noise_model')} "
        f"({inj.get('sigma_source')}). Foreground: {cfg.foreground.model} degree "
        f"{cfg.foreground.degree}; 21 cm model: {cfg.signal.model}.")]
    res_p = fit_dir / "residuals.json"
    if res_p.is_file():
        body = json.loads(res_p.read_text(encoding="utf-8"))
        blocks.append(Table(("sampler", "residual rms [mK]", "chi^2", "dof", "chi^2/dof",
                             "free parameters", "verdict"),
                            tuple((n, e["rms_mk"], e["chi2"], e["dof"], e["chi2_dof"], e["k"],
                                   e.get("verdict", "")) for n, e in body.items()),
                            caption="residual T_obs - median posterior model; chi^2 with the "
                                    "median posterior noise; chi^2/dof far from 1 means the "
                                    "model (or the noise) does not describe the data",
                            fmt="{:.3g}"))
    else:
        blocks.append(Text("Residuals: no residuals.json in fit/ (the fit ran without plots)."))
    for png in sorted(fit_dir.glob("predictive_*.png")):
        name = png.stem.removeprefix("predictive_")
        blocks.append(figs.make(f"predictive_{name}", lambda p, png=png: png,
                                f"{name}: residual with the 68/95 % posterior-predictive band"))
    return blocks


def _study_sections(run_dir: Path) -> list[Section]:
    out = []
    comp = run_dir / "compare" / "compare.json"
    if comp.is_file():
        rows = json.loads(comp.read_text(encoding="utf-8"))["rows"]
        wcols = [k for k in (rows[0] if rows else {}) if k.startswith("ln_bayes_width_x")]
        table = Table(("model", "seeds", "ln Z (mean)", "scatter", "dynesty err",
                       "ln B vs ref", "+-", "verdict",
                       *(f"ln B, W x {c.removeprefix('ln_bayes_width_x')}" for c in wcols),
                       "prior-sensitive", "k", "dBIC", "dAIC"),
                      tuple((r["model"], r["n_seeds"], r["logz_mean"], r["logz_scatter"],
                             r["logzerr_mean"], r["ln_bayes_vs_reference"], r["ln_bayes_err"],
                             r["verdict"], *(r[c] for c in wcols),
                             "YES" if r.get("prior_sensitive") else "no", r["k"],
                             r["dBIC_vs_reference"], r["dAIC_vs_reference"]) for r in rows),
                      caption="dynesty evidences; ln B > 0 favours the row over the reference "
                              "(first row); lower BIC/AIC is better; W x f: the foreground "
                              "prior width multiplied by f", fmt="{:.2f}")
        blocks_c: list[Any] = [table]
        flagged = [r["model"] for r in rows if r.get("prior_sensitive")]
        if flagged:
            blocks_c.insert(0, Text("WARNING: these Bayes factors depend on the foreground "
                                    "prior width (verdict flips or moves > 1 nat): "
                                    + "; ".join(flagged)))
        if rows:
            blocks_c.append(Text("Foreground degree chosen by the stability of the 21 cm "
                                 "posterior across degrees (independent of the prior width): "
                                 f"{rows[0].get('posterior_stable_degree')}."))
        out.append(Section("Model comparison", tuple(blocks_c)))
    else:
        out.append(Section("Model comparison", (Text(
            "Not run for this folder: `eorinfer compare CONFIG --out <this folder>/compare` "
            "adds the table of Bayes factors, BIC and AIC here."),)))
    sbc = run_dir / "sbc" / "sbc.json"
    if sbc.is_file():
        body = json.loads(sbc.read_text(encoding="utf-8"))
        blocks: list[Any] = [Table(
            ("sampler", "parameter", "draws", "coverage 68 %", "+-", "coverage 95 %", "+-",
             "rank uniformity p"),
            tuple((r["sampler"], r["parameter"], r["n_draws"], r.get("coverage_68"),
                   r.get("err_68"), r.get("coverage_95"), r.get("err_95"),
                   r["rank_uniform_p"]) for r in body["rows"]), fmt="{:.3f}"),
            Text(body.get("note", ""))]
        sv = body.get("verdict")
        if sv:
            blocks.insert(0, Text(f"SBC verdict: {sv['verdict'].upper()}"
                                  + (": " + "; ".join(sv["flagged"]) if sv["flagged"] else
                                     " (simultaneous ECDF bands, exact coverage intervals)")))
        for png in sorted((run_dir / "sbc").glob("sbc_*.png")):
            blocks.append(FigureRef(png.stem, _rel(png, run_dir), png.stem.replace("_", " ")))
        out.append(Section("Simulation-based calibration", tuple(blocks)))
    tol = run_dir / "tolerance"
    if tol.is_dir():
        blocks = [Text("Instrument tolerance study (eorinfer tolerance): bias of the "
                       "recovered signal parameters against the instrument-error level.")]
        tab = _read_csv(tol / "tolerance_summary.csv")
        if tab is not None:
            blocks.append(Table(tab[0], tab[1], caption="bias per error kind and level"))
        for md in sorted(tol.glob("*.md")):
            blocks.append(Text(md.read_text(encoding="utf-8")))
        for png in sorted(tol.glob("*.png")):
            blocks.append(FigureRef(f"tolerance_{png.stem}", _rel(png, run_dir), png.stem))
        out.append(Section("Instrument tolerance", tuple(blocks)))
    return out


def _provenance_section(run_dir: Path, figs: _Figures) -> list[Section]:
    from eorinfer.pipeline.stages import Ledger
    from eorinfer.report.pipeline_plots import plot_stage_times
    from eorinfer.utils.provenance import provenance

    ledger = Ledger(run_dir)
    times = ledger.timings()
    total = sum(t for _, t in times)
    rows = tuple((n, t) for n, t in times) + (("total (finished stages)", total),)
    blocks: list[Any] = [Table(("stage", "wall time [s]"), rows, fmt="{:.1f}"),
                         Text("The report stage itself is not in the table (it is being "
                              "written); rerunning a finished run skips finished stages.")]
    blocks.append(figs.make("stage_times", lambda p: plot_stage_times(times or [("none", 0)],
                                                                      p)))
    conf = run_dir / "config_complete.toml"
    prov = provenance()
    versions = "\n".join([f"eorinfer {prov['eorinfer_version']} (git {prov['git_hash']})",
                          f"python {prov['python']}"]
                         + [f"{k} {v}" for k, v in prov["packages"].items()])
    return [Section("Stage timings", tuple(blocks)),
            Section("Resolved configuration", (Code(conf.read_text(encoding="utf-8")
                                                    if conf.is_file() else "(missing)", "toml"),)),
            Section("Versions", (Code(versions),))]


def build_run_report(run_dir: str | os.PathLike[str], cfg: AnalysisConfig,
                     summaries: dict[str, Any],
                     log: Callable[[str], None] | None = None, plots: bool = True) -> list[Path]:
    """Draw the figures of a run folder and write ``report.html`` and ``report.md``.

    Parameters
    ----------
    run_dir : path
        The run folder.
    cfg : AnalysisConfig
        Its configuration.
    summaries : dict
        Stage name -> summary (from the ledger).
    log : callable, optional
        Progress lines.
    plots : bool
        Draw the figures (False: each is listed as not drawn, tables and text stay).

    Returns
    -------
    list of pathlib.Path
        The report files and every figure written.
    """
    run = Path(run_dir)
    log = log or (lambda message: None)
    figs = _Figures(run, log, draw=plots)
    sections: list[Section] = [*verdict_sections(run), _summary_section(cfg, summaries)]
    for build in (lambda: [_design_section(run, cfg, summaries, figs)],
                  lambda: [_chromaticity_section(run, summaries, figs)],
                  lambda: _inference_section(run, cfg, summaries, figs),
                  lambda: _study_sections(run)):
        try:
            sections.extend(build())
        except Exception as exc:  # noqa: BLE001 - report what failed, keep the rest
            log(f"  report section failed: {type(exc).__name__}: {exc}")
            sections.append(Section("Section not available", (Text(
                f"{type(exc).__name__}: {exc}"),)))
    sections.extend(_provenance_section(run, figs))
    if figs.missing:
        sections.insert(1, Section("Missing figures", (Table(
            ("figure", "reason"), tuple(figs.missing.items())),)))
    html, md = write_report(run, f"eorinfer run: {cfg.name}", sections)
    atomic_json(run / "report.json", {"figures": figs.drawn,
                                      "missing": figs.missing})
    return [html, md, run / "report.json", *figs.files]


def atomic_json(path: Path, body: dict[str, Any]) -> Path:
    """Write a JSON file atomically."""
    from eorinfer.utils.io import atomic_write_text

    return atomic_write_text(path, json.dumps(body, indent=1, default=str) + "\n")


def _summary_section(cfg: AnalysisConfig, sums: dict[str, Any]) -> Section:
    rows: list[tuple[str, Any]] = [("configuration", cfg.source or "built-in default")]
    pr = sums.get("prune", {})
    if pr:
        rows += [("antennas kept", pr.get("n_kept")),
                 ("eta_max at the first channel", pr.get("eta_max_first")),
                 ("Delta_rel (largest eta_max)", pr.get("delta_rel_max")),
                 ("Delta_rel, exact (largest)", pr.get("delta_rel_exact_max")),
                 ("sky efficiency, worst channel",
                  (pr.get("sensitivity") or {}).get("sky_efficiency_min"))]
        for text in (pr.get("sensitivity") or {}).get("warnings", ()):
            rows.append(("WARNING", text))
    rms = sums.get("simulate", {}).get("residual_rms_k", {})
    for lab in ("element", "array"):
        if lab in rms:
            rows.append((f"degree-7 residual rms, {lab} [mK]", rms[lab].get("7", np.nan) * 1e3))
    inj = sums.get("inject", {})
    if inj.get("measured"):
        rows.append(("measured spectrum", f"{inj.get('data_file')} ({inj.get('n_channels')} "
                                          f"channels, {inj.get('n_flagged')} flagged)"))
    if "snr_after_foreground" in inj:
        rows.append(("signal S/N, raw / after foreground projection",
                     f"{inj['snr_raw']:.1f} / {inj['snr_after_foreground']:.2f}"))
    if "prior_edges" in sums.get("fit", {}):
        rows.append(("posterior piled up at a prior edge",
                     "; ".join(sums["fit"]["prior_edges"]) or "none"))
    for name, e in sums.get("fit", {}).get("samplers", {}).items():
        if "logz" in e:
            rows.append((f"ln Z ({name})", f"{e['logz']:.2f} +- {e['logzerr']:.2f}"))
    return Section("Summary", (Table(("quantity", "value"), tuple(rows)),))
