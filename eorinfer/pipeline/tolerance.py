"""Instrument tolerance: Monte Carlo of antenna errors propagated to the recovered 21 cm signal.

Each draw of per-antenna errors (:mod:`eorinfer.beam.antenna_errors`: gain, phase, cable,
element pattern; and the spectrum's own calibration error, ``bandpass``) goes into a
:class:`~eorinfer.beam.perturbed.PerturbedStationBeam` (beamformer, or the correlation
paradigm of a pruned design); its 24 h drift-scan spectrum goes through the simulator's
:func:`eorinfer.drift.drift_average` with the configured sky and is fitted by the shared
:class:`~eorinfer.inference.fitter.SpectrumFitter`. The table of biases is
:mod:`eorinfer.pipeline.tolerance_table`, the files :mod:`eorinfer.pipeline.tolerance_io`.

Fit
---
The data are the noiseless perturbed spectrum plus the injected 21 cm signal. With
``tolerance.reference = "smooth"`` (the default) the error-free spectrum is first replaced by
its own degree-n log-polynomial fit and each draw adds only its change T_draw - T_error-free:
the error-free fit then recovers the truth and the biases isolate the instrument errors (the
design's own chromaticity is reported separately as ``design_bias_z``). With ``"simulated"``
the simulated spectra are fitted as they are. A maximum-
likelihood fit (:func:`scipy.optimize.least_squares`, started from the truth) of
exp(sum_i a_i (ln nu/nu_0)^i) + delta T_b(nu; theta) with the radiometer noise
sigma(nu) = T(nu) F(nu) / sqrt(dnu tau) (T the error-free spectrum; F the design's exact
noise factor, or its eta_max with ``noise.radiometer = "appendix"``) gives each draw's
parameters. The bias of a draw is its estimate minus the error-free estimate, in units of the
posterior sd from the Fisher matrix of the error-free fit; the trough (frequency and depth of
the model's minimum in the band) is treated the same way by the delta method. The error-free
fit is the same code path with exactly zero errors, so a level of 0 reproduces it bit for bit.

LST bins
--------
With ``likelihood.lst_bins`` = K >= 2 (and ``observation.lst_bins`` = K) every design's drift
scan is simulated in the simulator's K LST bins and the K spectra are fitted jointly: one
21 cm signal, each bin's own log-polynomial, each bin's own noise (it integrates tau / K;
the exact per-LST noise factor of ``likelihood.lst_noise``):
:mod:`eorinfer.pipeline.tolerance_joint`. The reference spectrum, the draws' changes and the
bandpass error apply to every bin alike; the biases are those of the joint estimate.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.antenna_errors import KINDS, LEVEL_FIELDS, LEVEL_UNITS, draw_errors, zero_errors
from eorinfer.beam.base import Beam
from eorinfer.beam.perturbed import PerturbedStationBeam
from eorinfer.config import AnalysisConfig
from eorinfer.config.pipeline import ToleranceConfig
from eorinfer.errors import ConfigError
from eorinfer.inference.build import Problem
from eorinfer.inference.fitter import FitOutcome, SpectrumFitter
from eorinfer.pipeline.tolerance_inputs import check_channels, drift_simulator, study_design
from eorinfer.pipeline.tolerance_table import ToleranceResult, bias_row, quantity_names, summarise
from eorinfer.products.design import DesignProduct
from eorinfer.utils.console import progress_log, progress_meter
from eorinfer.utils.io import atomic_write_text

_row = bias_row  # the name the tests and older callers use


def _eta_max(cfg: AnalysisConfig, design: DesignProduct) -> FloatArray:
    from eorinfer.pipeline.assemble_noise import noise_factor_for

    return noise_factor_for(cfg, design.freq_mhz, design=design, derive_missing=True)




def _levels(tcfg: ToleranceConfig) -> list[tuple[str, float]]:
    out = []
    for kind in tcfg.kinds:
        for level in getattr(tcfg, LEVEL_FIELDS[kind]):
            out.append((kind, float(level)))
    return out


def _draw_rng(seed: int, kind: str, level_index: int, draw: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(KINDS.index(kind),
                                                                         level_index, draw)))


@dataclass(frozen=True)
class _ErrorFree:
    """The error-free instrument and its fit: what every draw is compared with.

    Attributes
    ----------
    idx : ndarray of int, shape (n_freq,)
        Index of each analysed channel in the design's channel grid.
    t_ref : ndarray, shape (n_freq,) or (K, n_freq)
        Simulated error-free spectrum (K LST bins: each bin's), K.
    base : ndarray, shape of ``t_ref``
        The spectrum the errors' changes are added to (``t_ref`` or its smooth fit, each
        bin's), K.
    signal_k : ndarray, shape (n_freq,)
        Injected 21 cm signal, K.
    eta : ndarray, shape (n_freq,)
        Noise factor of the radiometer noise.
    fitter : SpectrumFitter
        A :class:`~eorinfer.pipeline.tolerance_joint.JointSpectrumFitter` for K bins.
    ref : FitOutcome
        Fit of ``base + signal_k``.
    sd : ndarray, shape (n_fit + 2,)
        Posterior sd of the quantities (Fisher matrix at the truth).
    paradigm : str
        The perturbed beam's instrument ('beamformer' or 'correlation').
    """

    idx: np.ndarray
    t_ref: FloatArray
    base: FloatArray
    signal_k: FloatArray
    eta: FloatArray
    fitter: SpectrumFitter
    ref: FitOutcome
    sd: FloatArray
    paradigm: str


def _error_free(cfg: AnalysisConfig, design: DesignProduct, element: Beam,
                simulate_fn: Callable[[Beam], FloatArray], model: Any,
                theta_true: FloatArray, freq: FloatArray,
                fg: tuple[int, float]) -> _ErrorFree:
    """Simulate and fit the error-free instrument (see the module docstring).

    ``fg``: the log-polynomial's degree and reference frequency (MHz) of the fit.
    """
    tcfg = cfg.tolerance
    degree, ref_freq = fg
    signal_k = 1e-3 * np.asarray(model(freq, theta_true), float)
    idx = np.array([int(np.argmin(np.abs(design.freq_mhz - f))) for f in freq])
    beam = PerturbedStationBeam(element, design, zero_errors(
        design.freq_mhz.size, design.n_antennas, tcfg.cable_velocity_factor), tcfg.paradigm)
    t_ref = simulate_fn(beam)
    if tcfg.reference == "smooth":
        from eorinfer.foreground.logpoly import fit_logpoly

        base = np.array([fit_logpoly(freq, row, degree, ref_freq).model_k
                         for row in np.atleast_2d(t_ref)]).reshape(np.shape(t_ref))
    else:
        base = t_ref
    eta = _eta_max(cfg, design)[idx]
    from eorinfer.pipeline.assemble_noise import delta_rel_for

    fit_names = tuple(tcfg.fit_params) or tuple(model.param_names)
    if np.ndim(t_ref) == 2:  # K LST bins: each integrates tau / K, its own noise factor
        from eorinfer.pipeline.tolerance_joint import JointSpectrumFitter, lst_noise_factors

        n_bins = int(np.shape(t_ref)[0])
        f_k = lst_noise_factors(cfg, design, idx, eta, n_bins)
        sigma = t_ref * np.sqrt(n_bins) * np.array([delta_rel_for(cfg, f) for f in f_k])
        fitter: SpectrumFitter = JointSpectrumFitter(
            freq, sigma, model, theta_true, fit_names, degree, ref_freq,
            fit_field="tolerance.fit_params")
    else:
        sigma = t_ref * delta_rel_for(cfg, eta)
        fitter = SpectrumFitter(freq, sigma, model, theta_true, fit_names, degree, ref_freq,
                                fit_field="tolerance.fit_params")
    data_ref = base + signal_k
    ref = fitter.fit(data_ref)
    sd_sig, sd_tr = fitter.posterior_sd(fitter.fit_foreground(data_ref), data_ref)
    return _ErrorFree(idx=idx, t_ref=t_ref, base=base, signal_k=signal_k, eta=eta,
                      fitter=fitter, ref=ref, sd=np.concatenate([sd_sig, sd_tr]),
                      paradigm=beam.paradigm)


def _reference_record(study: _ErrorFree, theta_true: FloatArray, reference: str,
                      freq: FloatArray, log: Callable[[str], None]) -> dict[str, Any]:
    """Truth, error-free fit, sd and the design's own fit: ``ToleranceResult.reference``."""
    fitter, ref, sd = study.fitter, study.ref, study.sd
    design_fit = fitter.fit(study.t_ref + study.signal_k) if reference == "smooth" else ref
    truth_q = np.concatenate([theta_true[fitter.fit_idx], fitter.trough(theta_true)])
    ref_q = np.concatenate([ref.signal_theta[fitter.fit_idx], ref.trough])
    design_q = np.concatenate([design_fit.signal_theta[fitter.fit_idx], design_fit.trough])
    names = quantity_names(fitter.fit_names)
    sd_safe = np.where(sd > 0, sd, np.inf)

    def named(values: FloatArray) -> dict[str, float]:
        return dict(zip(names, values.tolist(), strict=True))

    log(f"error-free design itself: chi2 = {design_fit.chi2:.3g}, bias/sd vs truth "
        + ", ".join(f"{n} {z:.3g}" for n, z in zip(names, (design_q - truth_q) / sd_safe,
                                                     strict=True)))
    log(f"error-free fit chi2 = {ref.chi2:.3g}; sd = "
        + ", ".join(f"{n} {s:.3g}" for n, s in zip(names, sd, strict=True)))
    return {
        "quantities": list(names), "truth": named(truth_q), "error_free_fit": named(ref_q),
        "posterior_sd": named(sd), "error_free_bias_z": named((ref_q - truth_q) / sd_safe),
        "design_fit": named(design_q), "design_bias_z": named((design_q - truth_q) / sd_safe),
        "design_chi2": design_fit.chi2, "reference_spectrum": reference,
        "sigma_k": np.reshape(fitter.sigma, np.shape(study.t_ref)).tolist(),
        "t_ref_k": study.t_ref.tolist(), "freq_mhz": freq.tolist(), "chi2": ref.chi2,
        "dof": int(getattr(fitter, "n_data", freq.size) - fitter.n_fg - fitter.fit_idx.size),
    }


def _read_checkpoint(ck: Path | None) -> dict[tuple[str, float, int], dict[str, Any]]:
    """Finished rows of a checkpoint file, by (kind, level, draw)."""
    done: dict[tuple[str, float, int], dict[str, Any]] = {}
    if ck is not None and ck.is_file():
        for r in json.loads(ck.read_text(encoding="utf-8")).get("rows", []):
            done[(r["kind"], float(r["level"]), int(r["draw"]))] = r
    return done


def _fit_draw(tcfg: ToleranceConfig, study: _ErrorFree, design: DesignProduct, element: Beam,
              simulate_fn: Callable[[Beam], FloatArray], kind: str, level: float,
              level_index: int, draw: int) -> FitOutcome:
    """Draw one error realisation, simulate its spectrum and fit it."""
    if level == 0:
        return study.ref  # exactly the error-free instrument: the same fit
    rng = _draw_rng(tcfg.seed, kind, level_index, draw)
    errs = draw_errors(kind, level, design.freq_mhz.size, design.n_antennas, rng,
                       tcfg.cable_velocity_factor, tcfg.per_channel)
    if kind == "bandpass":
        t = study.t_ref  # the beam is untouched; the spectrum's calibration is not
    else:
        t = simulate_fn(PerturbedStationBeam(element, design, errs, tcfg.paradigm))
    data = study.base + (t - study.t_ref) + study.signal_k  # exactly data_ref for t == t_ref
    return study.fitter.fit(data * (1.0 + errs.bandpass[study.idx]))


def _draw_rows(tcfg: ToleranceConfig, study: _ErrorFree, design: DesignProduct, element: Beam,
               simulate_fn: Callable[[Beam], FloatArray], ck: Path | None,
               progress: bool) -> list[dict[str, Any]]:
    """Every (kind, level, draw) row, resuming from and writing to the checkpoint ``ck``.

    ``progress``: a bar over all draws on a terminal (one line per 30 s in a log), and one
    line per finished level.
    """
    done = _read_checkpoint(ck)
    rows: list[dict[str, Any]] = []
    level_lists = {k: [float(v) for v in getattr(tcfg, LEVEL_FIELDS[k])] for k in tcfg.kinds}
    levels = _levels(tcfg)
    with progress_meter("tolerance", len(levels) * tcfg.n_draws, enabled=progress,
                        unit="draw") as meter:
        for kind, level in levels:
            li = level_lists[kind].index(level)
            for draw in range(tcfg.n_draws):
                key = (kind, level, draw)
                if key in done:
                    rows.append(done[key])
                    continue
                outcome = _fit_draw(tcfg, study, design, element, simulate_fn, kind, level,
                                    li, draw)
                rows.append(bias_row(kind, level, draw, outcome, study.ref, study.sd,
                                     study.fitter, tcfg.sd_threshold))
                if ck is not None:
                    atomic_write_text(ck, json.dumps({"rows": rows}, default=float))  # inf ok
                meter(len(rows), f"{kind} {level:g}{LEVEL_UNITS[kind]}")
            zmed = np.median([r["max_abs_z"] for r in rows[-tcfg.n_draws:]])
            meter(len(rows))
            meter.write(f"tolerance: {kind} rms {level:g}{LEVEL_UNITS[kind]}: max|bias|/sd "
                        f"median {zmed:.3g}")
    return rows


def _problem_model(problem: Problem, freq: FloatArray
                   ) -> tuple[Any, FloatArray, tuple[int, float]]:
    """The signal model, its injected values and the foreground (degree, nu_0) of a problem."""
    model = problem.sky_model.signal
    if model is None:
        raise ConfigError("problem.signal", None, "a 21 cm model to fit (the study measures "
                          "its bias)")
    truth = problem.data.truth or {}
    missing = [n for n in model.param_names if n not in truth]
    if missing:
        raise ConfigError("problem.data.truth", sorted(truth), "the injected value of every "
                          f"signal parameter ({', '.join(missing)} missing): mock data")
    if np.shape(problem.data.freq_mhz) != np.shape(freq) or not np.allclose(
            problem.data.freq_mhz, freq, rtol=0, atol=1e-9):
        raise ConfigError("problem.data.freq_mhz", int(np.size(problem.data.freq_mhz)),
                          f"the analysed channels of freqs ({freq.size} from {freq[0]:g} "
                          f"to {freq[-1]:g} MHz)")
    fgb = problem.sky_model.foreground
    theta = np.array([truth[n] for n in model.param_names], float)
    return model, theta, (int(fgb.degree), float(fgb.ref_freq_mhz))


def _fit_model(cfg: AnalysisConfig, problem: Problem | None, freq: FloatArray
               ) -> tuple[Any, FloatArray, tuple[int, float]]:
    """The signal model, its injected values and the log-polynomial (degree, nu_0) to fit.

    From ``[signal]`` and ``[foreground]``, or from a Python-built ``problem``.

    Raises
    ------
    ConfigError
        For a foreground family other than ``logpoly``.
    """
    from eorinfer.signal.registry import signal_from_config

    if problem is None:
        model, theta_true = signal_from_config(cfg.signal)
        family, fg = cfg.foreground.model, (cfg.foreground.degree, cfg.foreground.ref_freq_mhz)
        field = "foreground.model"
    else:
        model, theta_true, fg = _problem_model(problem, freq)
        family, field = problem.sky_model.foreground.family, "problem.foreground"
    if family != "logpoly":
        raise ConfigError(field, family, "'logpoly' for the tolerance study")
    return model, theta_true, fg


def run_tolerance(cfg: AnalysisConfig, *, design: DesignProduct | None = None,
                  element: Beam | None = None,
                  checkpoint: str | os.PathLike[str] | None = None, progress: bool = False,
                  simulate_fn: Callable[[Beam], FloatArray] | None = None,
                  problem: Problem | None = None) -> ToleranceResult:
    """Run the instrument-tolerance Monte Carlo an analysis configuration describes.

    The instrument (design, element, errors, sky, site, noise) comes from the configuration;
    the model fitted to every draw, with its injected truth, from the configuration's
    ``[signal]`` and ``[foreground]`` or from a ``problem`` built in Python (a plug-in's
    signal model object included).

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``tolerance``, ``freqs``, ``sky``, ``site``, ``beam`` (``design`` and
        ``element``), ``array``/``design`` (for the analytic fallback design), ``signal``,
        ``foreground``, ``noise`` and ``observation.integration_days``.
    design : DesignProduct, optional
        Weights and positions; default ``read_design(cfg.design.file)``, or without one the
        analytic Gaussian-taper grid of :func:`gaussian_taper_design`.
    element : Beam, optional
        Element pattern; default the configured ``beam.element``.
    checkpoint : path, optional
        JSON file of finished rows; rows already there are not recomputed (resume).
    progress : bool
        Progress messages on stderr.
    simulate_fn : callable, optional
        ``beam -> T_24h (K)`` replacing the drift scan (for tests); with K >= 2 LST bins
        ``beam -> T (K, n_freq)``, each bin's spectrum.
    problem : Problem, optional
        The model to fit (:meth:`eorinfer.Problem.from_objects` or ``from_config``): its
        signal model (not None), its log-polynomial foreground's degree and reference
        frequency, and the injected values of every signal parameter in
        ``problem.data.truth``. Its data's frequencies must be the analysed channels
        (``freqs``); the spectra themselves are the study's simulations.

    Returns
    -------
    ToleranceResult
    """
    from eorinfer.beam.factory import make_element
    from eorinfer.pipeline.observed_data import check_lst_command

    check_lst_command(cfg, "eorinfer tolerance")  # before any simulation
    tcfg = cfg.tolerance
    freq = cfg.freqs.grid()
    model, theta_true, fg = _fit_model(cfg, problem, freq)
    if design is None:
        design = study_design(cfg, freq)
    check_channels(design, freq)
    if element is None:
        element = make_element(dataclasses.replace(cfg.beam, kind=cfg.beam.element))
    if simulate_fn is None:
        simulate_fn = drift_simulator(cfg, freq)

    log = progress_log(progress, "tolerance: ")

    study = _error_free(cfg, design, element, simulate_fn, model, theta_true, freq, fg)
    reference = _reference_record(study, theta_true, tcfg.reference, freq, log)
    ck = Path(checkpoint) if checkpoint is not None else None
    rows = _draw_rows(tcfg, study, design, element, simulate_fn, ck, progress)
    summary, line = summarise(rows, tcfg.sd_threshold)
    meta = {"signal_model": model.name, "fit_params": list(study.fitter.fit_names),
            "foreground_degree": fg[0], "n_antennas": design.n_antennas,
            "n_kept": int(np.sum(design.kept)), "design": design.optimizer or design.layout,
            "paradigm": study.paradigm, "element": element.label,
            "threshold_sd": tcfg.sd_threshold,
            "eta_max_range": [float(study.eta.min()), float(study.eta.max())]}
    if np.ndim(study.t_ref) == 2:  # an LST-resolved study: K bins fitted jointly
        meta["lst_bins"] = int(np.shape(study.t_ref)[0])
    return ToleranceResult(rows=rows, summary=summary, thresholds=line, reference=reference,
                           meta=meta)


# --------------------------------------------------------------------------- output
