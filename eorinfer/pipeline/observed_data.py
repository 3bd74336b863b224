"""Observed spectra: mock data from the simulator, or a spectrum read from a file.

Noise (radiometer equation): sigma(nu) = T(nu) Delta_rel(nu), with Delta_rel and the noise
factor behind it from :mod:`eorinfer.pipeline.assemble_noise` (``noise_factor_for`` and
``relative_noise`` are re-exported here). The spectrum type and its file format are
:mod:`eorinfer.products.observed`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config import AnalysisConfig
from eorinfer.errors import ConfigError, InputError, plain
from eorinfer.inference.joint_lst import lst_name
from eorinfer.inference.model import ForegroundBasis
from eorinfer.pipeline.assemble_noise import noise_factor_for, relative_noise
from eorinfer.products.design import DesignProduct
from eorinfer.products.observed import (
    LSTSpectra,
    ObservedSpectrum,
    lst_spectra_from_fields,
    read_observed_fields,
)

__all__ = ["as_lst_spectra", "check_lst_command", "lst_relative_noise", "mock_data",
           "mock_lst_data", "noise_factor_for", "read_spectrum_data", "relative_noise"]


def check_lst_command(cfg: AnalysisConfig, command: str, *, simulated: bool = True) -> None:
    """Refuse, before any work, a K >= 2 LST-resolved configuration a command cannot run.

    ``eorinfer run``, ``sbc`` and ``tolerance`` simulate their own K-bin spectra, so with
    ``likelihood.lst_bins`` = K >= 2 the simulator must make K LST bins
    (``observation.lst_bins`` = K), and the joint fit must be one the package supports (no
    fitted noise level, no profiled maxsmooth foreground). K = 0 and 1 pass unchecked.

    Parameters
    ----------
    cfg : AnalysisConfig
    command : str
        The command's name in the message ("eorinfer run", ...).
    simulated : bool
        Whether the command simulates its spectra (False: a data file with K bins is fitted,
        ``observation.lst_bins`` does not enter).

    Raises
    ------
    ConfigError
        Naming the key, its value and what is allowed.
    """
    n_bins = int(cfg.likelihood.lst_bins)
    if n_bins < 2:
        return
    if simulated and cfg.observation.lst_bins != n_bins:
        raise ConfigError("likelihood.lst_bins", n_bins, f"observation.lst_bins = {n_bins} for "
                          f"{command} (it simulates the LST bins it fits; observation.lst_bins "
                          f"is {cfg.observation.lst_bins})")
    if cfg.noise.model == "fit":
        raise ConfigError("likelihood.lst_bins", n_bins, "0 or 1 with noise.model = 'fit' (a "
                          "fitted noise level per LST bin is not supported)")
    if cfg.foreground.model == "maxsmooth":
        raise ConfigError("likelihood.lst_bins", n_bins, "0 or 1 with foreground.model = "
                          "'maxsmooth' (profiled per bin: not supported)")


def mock_data(cfg: AnalysisConfig, sky_k: FloatArray | None = None,
              freq_mhz: FloatArray | None = None, *,
              design: DesignProduct | None = None) -> ObservedSpectrum | LSTSpectra:
    """Simulated sky + injected 21 cm signal + a seeded radiometer-noise realisation.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses the simulator sections, ``signal``, ``noise``, ``foreground`` and
        ``likelihood.lst_bins`` (K >= 1: an LST-resolved fit, :func:`mock_lst_data`).
    sky_k, freq_mhz : ndarray, shape (n_freq,), optional
        A precomputed noiseless sky spectrum (skips
        :func:`eorinfer.pipeline.assemble_simulate.simulate`).
    design : DesignProduct, optional
        The design of a station beam, for the simulation and the noise factor (default: the
        one ``design.file`` names).

    Returns
    -------
    ObservedSpectrum
        For ``likelihood.lst_bins = 0``; an :class:`LSTSpectra` for K >= 1.
    """
    if cfg.likelihood.lst_bins >= 1:
        return mock_lst_data(cfg, sky_k, freq_mhz, design=design)
    return _mock_24h(cfg, sky_k, freq_mhz, design=design)


def _signal_truth(cfg: AnalysisConfig, freq: FloatArray) -> tuple[FloatArray, dict[str, float]]:
    """The injected dT_b (mK, shape (n_freq,)) and the signal parameters by name."""
    from eorinfer.signal.registry import signal_from_config

    if cfg.signal.model == "none":
        return np.zeros_like(freq), {}
    model, theta = signal_from_config(cfg.signal)
    sig_mk = np.asarray(model(freq, theta), float)
    return sig_mk, {n: float(v) for n, v in zip(model.param_names, theta, strict=True)}


def _foreground_basis(cfg: AnalysisConfig, freq: FloatArray) -> ForegroundBasis:
    if cfg.foreground.model == "regions":  # needs the instrument's (24 h) templates
        from eorinfer.pipeline.assemble_regions import regions_basis
        return regions_basis(cfg, freq)  # type: ignore[return-value]
    return ForegroundBasis(freq, cfg.foreground.model, cfg.foreground.degree,
                           cfg.foreground.ref_freq_mhz, cfg.foreground.beta)


def _mock_24h(cfg: AnalysisConfig, sky_k: FloatArray | None, freq_mhz: FloatArray | None, *,
              design: DesignProduct | None) -> ObservedSpectrum:
    """:func:`mock_data` of the 24 h average (``likelihood.lst_bins`` = 0 or 1)."""
    if sky_k is None:
        from eorinfer.pipeline.assemble_simulate import simulate

        spec = simulate(cfg, design=design)
        freq, sky = np.asarray(spec.freq_mhz, float), np.asarray(spec.t_ant_k, float)
        labels = {"sky_label": spec.sky_label, "beam_label": spec.beam_label}
    else:
        freq = np.asarray(freq_mhz, float)
        sky = np.asarray(sky_k, float)
        labels = {"sky_label": "given", "beam_label": "given"}
    sig_mk, truth = _signal_truth(cfg, freq)
    t_true = sky + 1e-3 * sig_mk
    rel = relative_noise(cfg, freq, sky, design) if cfg.noise.sigma_k is None else None
    sigma = np.full(freq.shape, float(cfg.noise.sigma_k)) if rel is None else t_true * rel
    noise = np.zeros_like(freq)
    if cfg.noise.inject:
        noise = np.random.default_rng(cfg.noise.seed).standard_normal(freq.size) * sigma
    fg = _foreground_basis(cfg, freq)
    coeffs, _ = fg.least_squares(sky, sigma)
    truth.update({n: float(v) for n, v in zip(fg.param_names, coeffs, strict=True)})
    meta = {"signal_mk": sig_mk.tolist(), "t_fg_k": sky.tolist(),
            "noise_seed": int(cfg.noise.seed), "source": "mock", **labels}
    return ObservedSpectrum(freq_mhz=freq, t_k=t_true + noise, sigma_k=sigma, truth=truth,
                            meta=meta, delta_rel=rel if rel is not None else sigma / t_true)


def as_lst_spectra(data: ObservedSpectrum, lst_hour: float = 12.0) -> LSTSpectra:
    """A 24 h spectrum as one LST bin (K = 1; the arrays' values unchanged).

    Parameters
    ----------
    data : ObservedSpectrum
        Mock data, without channel weights.
    lst_hour : float
        The bin's centre, h.

    Returns
    -------
    LSTSpectra
        Whose :meth:`~LSTSpectra.bin` (0) has the same ``t_k``, ``sigma_k``, ``delta_rel``
        and truth as ``data``.
    """
    if data.weights is not None:
        raise ConfigError("likelihood.lst_bins", 1, "0 for a measured spectrum with channel "
                          "weights (an LST-resolved fit takes mock or LST-binned data)")
    meta = dict(data.meta)
    if "t_fg_k" in meta:
        meta["t_fg_k"] = [list(meta["t_fg_k"])]
    return LSTSpectra(freq_mhz=data.freq_mhz, lst_hours=np.array([lst_hour]),
                      t_k=np.asarray(data.t_k)[None, :],
                      sigma_k=np.asarray(data.sigma_k)[None, :],
                      truth=data.truth, meta=meta,
                      delta_rel=None if data.delta_rel is None else data.delta_rel[None, :])


def lst_relative_noise(cfg: AnalysisConfig, freq_mhz: FloatArray, sky_24_k: FloatArray,
                       sky_lst_k: FloatArray, design: DesignProduct | None = None) -> FloatArray:
    """Delta_rel of each of K LST bins: F_k(nu) sqrt(K) / sqrt(dnu tau), shape (K, n_freq).

    Each bin integrates tau / K. Its noise factor F_k follows ``likelihood.lst_noise``:

    - ``"exact"`` (default): the exact factor of the bin's own sky. With a design (given, or
      ``design.file``): computed from its weights and kept antennas with the sky at the bin
      (:func:`design_lst_noise`; the design product stores only its 24 h factor); a single
      element: F_k = 1 + T_rcv / T_k (:func:`noise_factor_for` of the bin's spectrum);
      ``noise.eta_max`` or the Appendix's eta_max (no sky dependence): F_24 in every bin.
    - ``"day"``: the 24 h factor F_24 of :func:`noise_factor_for` in every bin.

    Parameters
    ----------
    cfg : AnalysisConfig
    freq_mhz : ndarray, shape (n_freq,)
    sky_24_k : ndarray, shape (n_freq,)
        The 24 h average antenna temperature, K.
    sky_lst_k : ndarray, shape (K, n_freq)
        Each bin's antenna temperature, K.
    design : DesignProduct, optional

    Returns
    -------
    ndarray, shape (K, n_freq)
    """
    sky_lst = np.atleast_2d(np.asarray(sky_lst_k, float))
    n_bins = sky_lst.shape[0]
    rel_24 = relative_noise(cfg, freq_mhz, sky_24_k, design)
    exact = cfg.noise.eta_max is None and cfg.noise.radiometer == "exact"
    if cfg.likelihood.lst_noise == "day" or not exact:
        return np.sqrt(n_bins) * np.broadcast_to(rel_24, sky_lst.shape).copy()
    f_24 = noise_factor_for(cfg, freq_mhz, sky_24_k, design)
    if design is None and cfg.design.file:
        from eorinfer.products.design import read_design

        design = read_design(cfg.design.file)
    if design is not None:
        f_k = np.array([_on_grid(n.noise_factor, design.freq_mhz, freq_mhz, cfg)
                        for n in design_lst_noise(cfg, design, n_bins)])
    else:
        f_k = np.array([noise_factor_for(cfg, freq_mhz, row) for row in sky_lst])
    return np.sqrt(n_bins) * rel_24 * (f_k / f_24)


def design_lst_noise(cfg: AnalysisConfig, design: DesignProduct, n_bins: int) -> list[Any]:
    """The exact noise of each of K LST bins of a design, on the design's channels.

    The sky covariance at the K bin centres (LST 24 (k + 1/2) / K h, those of the simulator's
    LST bins) of the configured sky, site and element
    (:func:`eorinfer.design.sky_covariance.sky_covariance_for`), and for each the exact
    moments of the correlation paradigm of the kept antennas, the estimator behind the
    design's ``noise_factor`` (:func:`eorinfer.design.exact_noise.exact_noise_for`). The day
    mean of the bins' variances over the day mean of their E[S_sky] is the 24 h factor with
    ``design.noise_lst_bins`` = K. Costs about K times the 24 h mean-sky shortcut.

    Parameters
    ----------
    cfg : AnalysisConfig
        ``sky``, ``site``, ``beam``, ``noise.receiver_temperature_k``, ``design.nside``,
        ``array.element_rotation_deg``.
    design : DesignProduct
    n_bins : int
        K.

    Returns
    -------
    list of ExactNoise
        One per bin (``noise_factor``, ``e_sky``, ``variance``: shape (n_freq_design,)).
    """
    from eorinfer.design.exact_noise import exact_noise_for, receiver_temperature
    from eorinfer.design.sky_covariance import ExactNoiseInputs, sky_covariance_for

    inputs = ExactNoiseInputs.from_sections(cfg.sky, cfg.site, cfg.beam, cfg.noise, cfg.design,
                                            cfg.array)
    f_d = np.asarray(design.freq_mhz, float)
    cov = sky_covariance_for(inputs, design, f_d, n_lst=int(n_bins))
    t_rcv = receiver_temperature(cfg.noise.receiver_temperature_k, f_d)
    return [exact_noise_for(design, design.weights, design.kept, c, t_rcv, "correlation")
            for c in cov]


def _on_grid(values: FloatArray, f_design: FloatArray, freq_mhz: FloatArray,
             cfg: AnalysisConfig) -> FloatArray:
    """A design curve interpolated to the data channels (which it must cover)."""
    f_d, v, f = (np.asarray(a, float) for a in (f_design, values, freq_mhz))
    tol = 1e-6 * max(1.0, float(np.max(np.abs(f_d))))
    if f.min() < f_d.min() - tol or f.max() > f_d.max() + tol:
        raise ConfigError("design.file", cfg.design.file or "the design product",
                          f"a design covering the data, {f.min():g}-{f.max():g} MHz")
    return np.interp(f, f_d, v)


def mock_lst_data(cfg: AnalysisConfig, sky_k: FloatArray | None = None,
                  freq_mhz: FloatArray | None = None, *,
                  design: DesignProduct | None = None, sky_24_k: FloatArray | None = None,
                  lst_hours: FloatArray | None = None,
                  labels: dict[str, str] | None = None) -> LSTSpectra:
    """Mock data of an LST-resolved fit: K = ``likelihood.lst_bins`` noisy LST bins.

    K = 1 is the 24 h average of :func:`mock_data` as one bin (identical values). For K >= 2
    bin k is the simulator's k-th LST spectrum (``observation.lst_bins`` must be K) plus the
    injected signal plus seeded noise of sd sigma_k = T_k Delta_rel_k
    (:func:`lst_relative_noise`; with ``noise.sigma_k`` that value is each bin's sigma).

    Parameters
    ----------
    cfg : AnalysisConfig
    sky_k, freq_mhz : optional
        A precomputed noiseless sky: shape (n_freq,) for K = 1, (K, n_freq) for K >= 2 (its
        24 h average then is the mean of the bins unless ``sky_24_k`` is given).
    design : DesignProduct, optional
    sky_24_k : ndarray, shape (n_freq,), optional
        The 24 h average of a given K-bin sky, K (the simulator's ``t_ant_k``).
    lst_hours : ndarray, shape (K,), optional
        The bin centres of a given sky, h (default (k + 1/2) 24 / K).
    labels : dict, optional
        ``sky_label`` and ``beam_label`` of a given sky (default "given").

    Returns
    -------
    LSTSpectra

    Raises
    ------
    ConfigError
        When ``observation.lst_bins`` differs from K >= 2.
    """
    n_bins = int(cfg.likelihood.lst_bins)
    if n_bins == 1:
        return as_lst_spectra(_mock_24h(cfg, sky_k, freq_mhz, design=design))
    if sky_k is None:
        if cfg.observation.lst_bins != n_bins:
            raise ConfigError("likelihood.lst_bins", n_bins, f"observation.lst_bins = {n_bins} "
                              f"(the LST bins the simulator makes; it is "
                              f"{cfg.observation.lst_bins})")
        from eorinfer.pipeline.assemble_simulate import simulate

        spec = simulate(cfg, design=design)
        freq = np.asarray(spec.freq_mhz, float)
        sky_lst = np.asarray(spec.t_lst_k, float)
        sky_24, lst = np.asarray(spec.t_ant_k, float), np.asarray(spec.lst_hours, float)
        labels = {"sky_label": spec.sky_label, "beam_label": spec.beam_label}
    else:
        freq, sky_lst = np.asarray(freq_mhz, float), np.atleast_2d(np.asarray(sky_k, float))
        if sky_lst.shape[0] != n_bins:
            raise ConfigError("likelihood.lst_bins", n_bins, f"a noiseless sky of {n_bins} "
                              f"LST bins, shape ({n_bins}, n_freq) (given: {sky_lst.shape[0]}"
                              ")")
        sky_24 = sky_lst.mean(axis=0) if sky_24_k is None else np.asarray(sky_24_k, float)
        lst = ((np.arange(n_bins) + 0.5) * 24.0 / n_bins if lst_hours is None
               else np.asarray(lst_hours, float))
        labels = dict(labels or {"sky_label": "given", "beam_label": "given"})
    return _noisy_lst(cfg, freq, lst, sky_lst, sky_24, labels, design)


def _noisy_lst(cfg: AnalysisConfig, freq: FloatArray, lst: FloatArray, sky_lst: FloatArray,
               sky_24: FloatArray, labels: dict[str, str],
               design: DesignProduct | None) -> LSTSpectra:
    """Signal + seeded noise on K noiseless bins (:func:`mock_lst_data`)."""
    sig_mk, truth = _signal_truth(cfg, freq)
    t_true = sky_lst + 1e-3 * sig_mk[None, :]
    if cfg.noise.sigma_k is None:
        rel = lst_relative_noise(cfg, freq, sky_24, sky_lst, design)
        sigma = t_true * rel
    else:
        sigma = np.full(t_true.shape, float(cfg.noise.sigma_k))
        rel = sigma / t_true
    noise = np.zeros_like(t_true)
    if cfg.noise.inject:
        noise = np.random.default_rng(cfg.noise.seed).standard_normal(t_true.shape) * sigma
    fg = _foreground_basis(cfg, freq)
    for k in range(sky_lst.shape[0]):
        coeffs, _ = fg.least_squares(sky_lst[k], sigma[k])
        truth.update({lst_name(n, k): float(v)
                      for n, v in zip(fg.param_names, coeffs, strict=True)})
    meta = {"signal_mk": sig_mk.tolist(), "t_fg_k": sky_lst.tolist(),
            "noise_seed": int(cfg.noise.seed), "source": "mock",
            "lst_noise": cfg.likelihood.lst_noise, **labels}
    return LSTSpectra(freq_mhz=freq, lst_hours=lst, t_k=t_true + noise, sigma_k=sigma,
                      truth=truth, meta=meta, delta_rel=rel)


def read_spectrum_data(path: str | os.PathLike[str], cfg: AnalysisConfig | None = None, *,
                       design: DesignProduct | None = None) -> ObservedSpectrum | LSTSpectra:
    """Read a spectrum to fit.

    Accepted: netCDF with ``t_k`` (and ``sigma_k``; from :func:`write_observed_spectrum` or
    the pipeline's ``data.nc``) or ``t_ant_k`` (from ``eorinfer simulate``), a text file
    with columns nu [MHz], T [K][, sigma [K]], or the LST text format (``lst_h nu_mhz t_k
    [sigma_k [delta_rel]]``, :func:`eorinfer.products.observed.write_lst_text`). With
    ``likelihood.lst_bins`` = K >= 2 a simulator file's ``t_lst_k``
    (``observation.lst_bins`` = K) is read as K LST bins (noiseless, sigma from
    :func:`lst_relative_noise`).

    Parameters
    ----------
    path : path
    cfg : AnalysisConfig, optional
        Gives sigma from the radiometer equation when the file has none.
    design : DesignProduct, optional
        The design of a station beam, for that sigma (default: ``design.file``).

    Returns
    -------
    ObservedSpectrum
        Or an :class:`LSTSpectra` for a file with an ``lst`` dimension (t_k of dims
        (lst, freq), :mod:`eorinfer.products.observed`).

    Raises
    ------
    InputError
        Missing file, unknown layout, NaN or non-positive temperatures, or no sigma and
        no configuration to derive it from.
    """
    if cfg is not None and cfg.likelihood.lst_bins >= 2:
        simulated = _simulated_lst(path, cfg, design)
        if simulated is not None:
            return simulated
    fields = read_observed_fields(path)
    if "lst_hours" in fields:
        return _lst_from_fields(fields, path, cfg, design)
    if fields["sigma_k"] is None:
        if cfg is None:
            raise InputError(f"{plain(str(Path(path)))} has no sigma column; give a configuration")
        freq, t = fields["freq_mhz"], fields["t_k"]
        rel = relative_noise(cfg, freq, t, design) if cfg.noise.sigma_k is None else None
        fields["sigma_k"] = t * rel if rel is not None else np.full(freq.shape,
                                                                    float(cfg.noise.sigma_k))
        if rel is not None:
            fields["delta_rel"] = rel
    return ObservedSpectrum(**fields)



def _lst_from_fields(fields: dict[str, object], path: str | os.PathLike[str],
                     cfg: AnalysisConfig | None, design: DesignProduct | None) -> LSTSpectra:
    """An LST-resolved file's :class:`LSTSpectra`; sigma from :func:`lst_relative_noise`."""
    if fields["sigma_k"] is None:
        if cfg is None:
            raise InputError(f"{plain(str(Path(path)))} has no sigma_k; give a configuration")
        freq = np.asarray(fields["freq_mhz"], float)
        t = np.asarray(fields["t_k"], float)
        if cfg.noise.sigma_k is None:
            rel = lst_relative_noise(cfg, freq, t.mean(axis=0), t, design)
            fields["sigma_k"], fields["delta_rel"] = t * rel, rel
        else:
            fields["sigma_k"] = np.full(t.shape, float(cfg.noise.sigma_k))
    return lst_spectra_from_fields(fields)  # type: ignore[arg-type]


def _simulated_lst(path: str | os.PathLike[str], cfg: AnalysisConfig,
                   design: DesignProduct | None) -> LSTSpectra | None:
    """The LST bins ``t_lst_k`` of an ``eorinfer simulate`` file, else None."""
    from eorinfer.products.observed import NETCDF_SUFFIXES
    from eorinfer.products.spectrum import read_spectrum

    p = Path(path)
    if p.suffix not in NETCDF_SUFFIXES or not p.is_file():
        return None
    try:
        spec = read_spectrum(p)
    except InputError:
        return None
    if spec.t_lst_k is None or spec.lst_hours is None:
        return None
    fields: dict[str, object] = {
        "freq_mhz": np.asarray(spec.freq_mhz, float),
        "lst_hours": np.asarray(spec.lst_hours, float),
        "t_k": np.asarray(spec.t_lst_k, float), "sigma_k": None, "truth": None,
        "meta": {"source": str(p), "sky_label": spec.sky_label, "beam_label": spec.beam_label}}
    return _lst_from_fields(fields, p, cfg, design)
