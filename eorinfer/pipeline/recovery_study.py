"""What the array buys in recovered-signal terms: the recovery study (issue #25, item 5).

A *cell* is one way of observing and fitting the same sky and 21 cm signal: an instrument
(the single element, the full digitally beamformed station, or the station on its pruned
design), a sky (a uniform spectral index, or an index map: a construction name such as
``"brightness_latitude"`` or a FITS file), a foreground family with its degree (or N regions)
and the fitted product (the 24 h average, ``lst_bins = 0``, or K LST bins fitted jointly). For
each cell and noise seed the package's own chain runs: the noiseless sky spectrum through the
instrument (simulated once per instrument and sky), the injected signal and a seeded noise
realisation (:func:`~eorinfer.pipeline.observed_data.mock_data`, the instrument's own
radiometer noise), the Problem of the configured likelihood
(:func:`~eorinfer.pipeline.problem.build_problem`) and an evidence sampler on it and on the same
data without a signal. Per cell it reports, over the seeds:

- ``bias_sd``: the mean over seeds of (posterior mean - truth) / posterior sd, per 21 cm
  parameter, with its standard error (sd over seeds / sqrt(n));
- ``width``: the median posterior sd (the parameter's unit);
- ``coverage_68`` / ``coverage_95``: the fraction of seeds whose central 68 % / 95 % interval
  holds the truth, with its binomial error (a calibrated cell gives 0.68 / 0.95);
- ``ln_b``: the median ln B of signal vs no signal, with the seeds' 16-84 % range, the
  largest evidence error of the cell (``ln_b_err_max``) and ``prior_sensitive = None``: no
  prior-width reruns are made, so the line says "prior sensitivity not checked".

Every number carries its validity check: the number of seeds whose fits converged (the
sampler's own verdict) and, for ln B, the largest evidence error of the cell. Unconverged fits
are counted and kept out of the statistics, never silently.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from eorinfer.config import AnalysisConfig, config_from_dict, config_to_dict
from eorinfer.errors import ConfigError

Instrument = Literal["element", "array", "pruned"]
INSTRUMENTS: tuple[str, ...] = ("element", "array", "pruned")


@dataclass(frozen=True)
class StudyCell:
    """One cell of the recovery study.

    Attributes
    ----------
    instrument : {"element", "array", "pruned"}
        The single element (``beam.element``), the station on the full design, or the
        station on the pruned design (``design.prune``).
    sky : str
        ``"uniform"`` (``sky.spectral_index`` everywhere) or an ``sky.index_map`` value.
    foreground : str
        ``foreground.model`` of the fit.
    degree : int
        ``foreground.degree`` (``foreground.regions`` for ``"regions"``).
    lst_bins : int
        ``likelihood.lst_bins`` of the fit (0: the 24 h average).
    """

    instrument: str
    sky: str
    foreground: str
    degree: int
    lst_bins: int = 0

    @property
    def label(self) -> str:
        """A short name: ``instrument/sky/family-degree/24h`` (or ``LSTK``)."""
        fit = "24h" if self.lst_bins == 0 else f"LST{self.lst_bins}"
        return f"{self.instrument}/{self.sky}/{self.foreground}-{self.degree}/{fit}"

    def check(self) -> None:
        """Refuse an unknown instrument or a negative size in one line."""
        if self.instrument not in INSTRUMENTS:
            raise ConfigError("study.instrument", self.instrument, f"one of {INSTRUMENTS}")
        if self.degree < 0 or self.lst_bins < 0 or self.lst_bins == 1:
            raise ConfigError("study.cell", self.label, "degree >= 0 and lst_bins = 0 (24 h) "
                              "or >= 2")


def with_overrides(cfg: AnalysisConfig, overrides: Sequence[str]) -> AnalysisConfig:
    """``cfg`` with ``--set``-style overrides applied (validated as the CLI's are)."""
    return config_from_dict(config_to_dict(cfg), list(overrides)) if overrides else cfg


def sky_overrides(cell: StudyCell) -> list[str]:
    """The simulator's overrides of ``cell.sky`` (and its LST bins)."""
    out = [] if cell.sky == "uniform" else [f'sky.index_map="{cell.sky}"']
    if cell.lst_bins >= 2:
        out.append(f"observation.lst_bins={cell.lst_bins}")
    return out


def fit_overrides(cell: StudyCell) -> list[str]:
    """The fit's overrides of ``cell`` (foreground family, degree or regions, LST bins)."""
    out = [f'foreground.model="{cell.foreground}"', f"likelihood.lst_bins={cell.lst_bins}"]
    key = "foreground.regions" if cell.foreground == "regions" else "foreground.degree"
    return [*out, f"{key}={cell.degree}"]


def cell_config(cfg: AnalysisConfig, cell: StudyCell) -> AnalysisConfig:
    """``cfg`` with the cell's sky, fit and instrument (the fit's beam) applied."""
    from eorinfer.pipeline.run import element_config, station_config

    out = with_overrides(cfg, [*sky_overrides(cell), *fit_overrides(cell)])
    return element_config(out) if cell.instrument == "element" else station_config(out)


@dataclass
class Instruments:
    """The designs the station cells observe through (made once per study).

    Attributes
    ----------
    full, pruned : DesignProduct or None
        The full design and its pruned version; None for an element-only study.
    """

    full: Any = None
    pruned: Any = None

    def design(self, instrument: str) -> Any:
        """The design of ``instrument`` (None for the element)."""
        return {"element": None, "array": self.full, "pruned": self.pruned}[instrument]


def make_instruments(cfg: AnalysisConfig, cells: Sequence[StudyCell]) -> Instruments:
    """Design (and prune) the station once when any cell observes through it.

    The full design is ``design.file`` when it is set (checked against ``cfg``), else it is
    made here (:func:`~eorinfer.pipeline.assemble_design.run_design`).
    """
    from eorinfer.pipeline.assemble_design import check_design_for, prune_design, run_design
    from eorinfer.products.design import read_design

    kinds = {c.instrument for c in cells}
    if not kinds & {"array", "pruned"}:
        return Instruments()
    if cfg.design.file:
        full = read_design(cfg.design.file)
        check_design_for(full, cfg, cfg.design.file)
    else:
        full = run_design(cfg)
    return Instruments(full=full, pruned=prune_design(cfg, full).product if "pruned" in kinds
                       else None)


def noiseless_sky(cfg: AnalysisConfig, cell: StudyCell, inst: Instruments
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The cell's noiseless sky spectrum: (freq_mhz (F,), t_k (F,) or (K, F)), K)."""
    from eorinfer.pipeline.assemble_simulate import simulate

    spec = simulate(cell_config(cfg, cell), design=inst.design(cell.instrument))
    t = spec.t_lst_k if cell.lst_bins >= 2 else spec.t_ant_k
    return np.asarray(spec.freq_mhz, float), np.asarray(t, float)


def _moments(res: Any, names: Sequence[str]) -> dict[str, tuple[float, float, np.ndarray]]:
    """Per parameter: the posterior mean, sd and 2.5/16/84/97.5 % quantiles.

    The mean and sd are the Result's own (:meth:`Result.mean`, :meth:`Result.std`).
    """
    from eorinfer.results.mcse import weighted_quantile

    x, w = np.asarray(res.samples, float), np.asarray(res.weights, float)
    mean, sd = res.mean(), res.std()
    out = {}
    for name in names:
        j = list(res.param_names).index(name)
        q = np.asarray(weighted_quantile(x[:, j], w, np.array([0.025, 0.16, 0.84, 0.975])))
        out[name] = (float(mean[j]), float(sd[j]), q)
    return out


def _null_evidence(null: Any, sampler: Any, seed: int) -> tuple[float, float, bool]:
    """ln Z of the no-signal problem, its error and whether its run converged.

    With every foreground coefficient marginalised there is nothing to sample: Z is the
    marginal likelihood itself (error 0).
    """
    if null.priors.ndim == 0:
        logz = float(null.likelihood.log_likelihood(null.priors.full(np.zeros(0))))
        return logz, 0.0, True
    res = sampler.run(null.likelihood, null.priors, seed=seed)
    return float(res.logz), float(res.logzerr), bool(res.meta.get("converged", False))


def one_seed(cfg: AnalysisConfig, cell: StudyCell, freq: np.ndarray, sky: np.ndarray,
             inst: Instruments, seed: int, sampler: Any) -> dict[str, Any]:
    """Mock data of ``seed``, the signal fit and the no-signal fit: the seed's record."""
    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.pipeline.problem import build_problem

    ccfg = with_overrides(cell_config(cfg, cell), [f"noise.seed={seed}"])
    data = mock_data(ccfg, sky_k=sky, freq_mhz=freq, design=inst.design(cell.instrument))
    fit = build_problem(ccfg, data)
    signal_names = set(fit.sky_model.signal_names)
    null_cfg = dataclasses.replace(
        ccfg, signal=dataclasses.replace(ccfg.signal, model="none", params={}),
        priors={k: v for k, v in ccfg.priors.items() if k not in signal_names})
    null = build_problem(null_cfg, data)
    res = sampler.run(fit.likelihood, fit.priors, seed=seed)
    logz0, logz0_err, null_ok = _null_evidence(null, sampler, seed)
    names = [n for n in fit.sky_model.signal_names if n in res.param_names]
    mom = _moments(res, names)
    truth = {n: float(data.truth[n]) for n in names}
    return {"seed": seed, "converged": bool(res.meta.get("converged", False)) and null_ok,
            "z": {n: (mom[n][0] - truth[n]) / mom[n][1] for n in names},
            "sd": {n: mom[n][1] for n in names},
            "in68": {n: bool(mom[n][2][1] <= truth[n] <= mom[n][2][2]) for n in names},
            "in95": {n: bool(mom[n][2][0] <= truth[n] <= mom[n][2][3]) for n in names},
            "ln_b": float(res.logz - logz0),
            "ln_b_err": float(math.hypot(res.logzerr, logz0_err)),
            "sigma_min_mk": float(np.min(data.sigma_k) * 1e3)}


def summarise(cell: StudyCell, records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The cell's row from its seeds' records (converged fits only, counted)."""
    ok = [r for r in records if r["converged"]]
    row: dict[str, Any] = {"cell": cell.label, **dataclasses.asdict(cell),
                           "n_seeds": len(records), "n_converged": len(ok)}
    if not ok:
        return {**row, "verdict": "no converged fit"}
    n = len(ok)
    names = list(ok[0]["z"])
    z = {p: np.array([r["z"][p] for r in ok]) for p in names}
    row["bias_sd"] = {p: float(np.mean(z[p])) for p in names}
    row["bias_sd_err"] = {p: float(np.std(z[p], ddof=1) / math.sqrt(n)) if n > 1 else math.nan
                          for p in names}
    row["width"] = {p: float(np.median([r["sd"][p] for r in ok])) for p in names}
    for level in ("68", "95"):
        frac = {p: float(np.mean([r[f"in{level}"][p] for r in ok])) for p in names}
        row[f"coverage_{level}"] = frac
        row[f"coverage_{level}_err"] = {p: math.sqrt(max(f * (1 - f), 0.25 / n) / n)
                                        for p, f in frac.items()}
    lnb = np.array([r["ln_b"] for r in ok])
    row["ln_b"] = float(np.median(lnb))
    row["ln_b_range"] = [float(np.quantile(lnb, 0.16)), float(np.quantile(lnb, 0.84))]
    row["ln_b_err_max"] = float(max(r["ln_b_err"] for r in ok))
    row["prior_sensitive"] = None  # no prior-width reruns: not checked
    row["sigma_min_mk"] = float(ok[0]["sigma_min_mk"])
    row["verdict"] = "ok" if n == len(records) else f"{len(records) - n} unconverged fits left out"
    return row


def run_study(cfg: AnalysisConfig, cells: Sequence[StudyCell], seeds: Sequence[int], *,
              sampler: Any = None, log: Callable[[str], None] | None = None
              ) -> list[dict[str, Any]]:
    """The recovery study: one row per cell (:func:`summarise`), fitted over ``seeds``.

    Parameters
    ----------
    cfg : AnalysisConfig
        The base configuration (instrument, sky map, signal, noise, priors, sampler).
    cells : sequence of StudyCell
    seeds : sequence of int
        Noise seeds (at least 2; 20 or more for coverage).
    sampler : Sampler, optional
        An evidence sampler adapter (default: dynesty from ``[sampler]``).
    log : callable, optional
        Receives one progress line per cell.

    Returns
    -------
    list of dict
    """
    from eorinfer.samplers import from_config

    if len(seeds) < 2:
        raise ConfigError("study.seeds", list(seeds), "at least 2 noise seeds")
    for cell in cells:
        cell.check()
    sampler = from_config("dynesty", cfg.sampler) if sampler is None else sampler
    inst = make_instruments(cfg, cells)
    skies: dict[tuple[str, str, int], tuple[np.ndarray, np.ndarray]] = {}
    rows = []
    for cell in cells:
        key = (cell.instrument, cell.sky, cell.lst_bins)
        if key not in skies:
            skies[key] = noiseless_sky(cfg, cell, inst)
        freq, sky = skies[key]
        records = [one_seed(cfg, cell, freq, sky, inst, s, sampler) for s in seeds]
        rows.append(summarise(cell, records))
        if log is not None:
            log(format_row(rows[-1]))
    return rows


def format_row(row: dict[str, Any]) -> str:
    """One console line of a study row."""
    if "bias_sd" not in row:
        return f"{row['cell']}: {row['verdict']}"
    bias = ", ".join(f"{p} {v:+.2f}" for p, v in row["bias_sd"].items())
    cov = ", ".join(f"{p} {v:.2f}" for p, v in row["coverage_68"].items())
    return (f"{row['cell']}: bias/sd {bias}; 68 % coverage {cov}; ln B {row['ln_b']:.1f} "
            f"(16-84 % {row['ln_b_range'][0]:.1f}..{row['ln_b_range'][1]:.1f}, largest "
            f"evidence error {row['ln_b_err_max']:.2f}, prior sensitivity not checked); "
            f"{row['n_converged']}/{row['n_seeds']} converged")
