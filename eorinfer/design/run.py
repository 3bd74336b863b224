"""Design driver: a configuration in, a :class:`~eorinfer.products.design.DesignProduct` out.

:func:`run_design` builds the setup (:mod:`eorinfer.design.setup`), optimises the weights of
every channel (IDFT, PSO or the fast optimiser, see ``design.optimizer`` and
``design.coupling``, :mod:`eorinfer.design.channels`), then prunes redundant baselines and
fills eta_max and the exact noise (:func:`eorinfer.design.pruned.prune_design`), and returns
the product. With ``outdir`` it checkpoints every finished channel to
``design_checkpoint.npz`` (atomically, :mod:`eorinfer.design.checkpoint`), so a killed run
resumes without redoing them.

Channel coupling (``design.coupling``, fast optimiser): ``independent``, ``warm_start`` or
``joint`` (default: the warm-start solutions refined jointly on Legendre polynomials of
frequency, so the weights and the beam vary smoothly with frequency; DESIGN.md, "A lesson
from probing the design").
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config import AnalysisConfig
from eorinfer.config.core import to_dict
from eorinfer.design.channels import coupling_of, refine_joint, solve_channels
from eorinfer.design.checkpoint import CHECKPOINT, DesignCheckpoint, design_key
from eorinfer.design.element import element_beam
from eorinfer.design.exact_noise import sky_covariance_for
from eorinfer.design.layouts import Layout, make_layout
from eorinfer.design.optimise import EtaPenalty, SensitivityConstraint
from eorinfer.design.pruned import PruneOutcome, PruneSpec, kept_antennas, prune_design
from eorinfer.design.setup import NORMALISATION, DesignSetup, build_setup
from eorinfer.errors import ConfigError
from eorinfer.products.design import DesignProduct, read_design

__all__ = ["CHECKPOINT", "NORMALISATION", "check_design_matches", "chromaticity_check",
           "run_design", "weight_change"]


def _full_covariance(layout: Layout, sky_cov: FloatArray) -> FloatArray:
    """(n_freq, n_ant, n_ant) covariance from the lag form (grids) or as given."""
    if layout.p is not None and sky_cov.shape[1] != layout.n_antennas:
        from eorinfer.design.baselines import grid_frame

        kp, kq = grid_frame(layout.p, layout.q).lag_index()
        return sky_cov[:, kp, kq]
    return sky_cov


def weight_change(weights: FloatArray) -> FloatArray:
    """Channel-to-channel change of the weights, |w_c/|w_c| - w_c-1/|w_c-1||, shape (n_freq,).

    The first channel gets 0. The weights are compared after normalising each channel to unit
    norm (the overall scale is a gauge).

    Parameters
    ----------
    weights : ndarray, shape (n_freq, n_ant)

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    w = np.asarray(weights, float)
    u = w / np.linalg.norm(w, axis=1, keepdims=True)
    out = np.zeros(len(w))
    if len(w) > 1:
        d = u[1:] - u[:-1]
        out[1:] = np.linalg.norm(d, axis=1)
    return out


def _constraints(cfg: AnalysisConfig, setup: DesignSetup, sky_cov: FloatArray | None
                 ) -> list[SensitivityConstraint | None]:
    """The sky-efficiency constraint of every channel (``design.min_sky_efficiency``)."""
    dcfg = cfg.design
    if sky_cov is None:
        return [None] * len(setup.freq_mhz)
    full = _full_covariance(setup.layout, sky_cov)
    return [SensitivityConstraint.from_covariance(setup.layout, full[i], dcfg.min_sky_efficiency)
            for i in range(len(setup.freq_mhz))]


def _pre_pruned(cfg: AnalysisConfig, layout: Layout) -> tuple[PruneOutcome | None,
                                                               EtaPenalty | None]:
    """Antennas chosen before the weights (weight-independent strategies) and the penalty."""
    if not cfg.design.eta_penalty > 0:
        return None, None
    pre = None
    if cfg.prune.strategy in ("greedy", "search"):  # weight-independent: prune first
        pre = kept_antennas(layout.p, layout.q, PruneSpec.from_config(cfg.prune),
                            n_ant=layout.n_antennas)
    return pre, EtaPenalty.from_layout(layout, None if pre is None else pre.kept)


def _settings(cfg: AnalysisConfig, setup: DesignSetup, weights: FloatArray,
              joint_info: dict[str, Any]) -> dict[str, Any]:
    coupling = coupling_of(cfg.design)
    return {"array": to_dict(cfg.array), "design": to_dict(cfg.design), **setup.settings(),
            "coupling": coupling, "joint": joint_info,
            # w_ref = 1 is a gauge; a huge max |w| flags an optimum with w_ref -> 0
            # (superdirective weights that are fragile against gain errors)
            "max_abs_weight": np.abs(weights).max(axis=1).tolist(),
            "sweep": cfg.design.sweep if coupling in ("warm_start", "joint") else None,
            "sky_for_exact_noise": cfg.sky.map or "analytic",
            "latitude_deg": cfg.site.latitude_deg}


def run_design(cfg: AnalysisConfig, *, progress: bool = False,
               outdir: str | Path | None = None, element: Beam | None = None) -> DesignProduct:
    """Design the antenna weights of every channel of ``cfg``.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``freqs``, ``array``, ``design``, ``beam.element`` (and ``beam.*`` element
        settings) and ``prune``. With ``design.file`` set, that design.nc is read, checked
        against the configuration and returned instead.
    progress : bool
        Print one line per finished channel on stderr.
    outdir : path, optional
        Folder for the resume checkpoint (``design_checkpoint.npz``).
    element : Beam, optional
        Element pattern to use instead of the one ``beam.element`` describes.

    Returns
    -------
    DesignProduct
        weights (freq, antenna) with w_ref = 1, layout, kept antennas, eta_max and the exact
        noise of the kept set, per-channel objective and max_dev_db, settings, timings.
    """
    if cfg.design.file:
        product = read_design(cfg.design.file)
        check_design_matches(product, cfg)
        return product
    t_start = time.perf_counter()
    dcfg = cfg.design
    setup = build_setup(cfg, element)
    freq, layout = setup.freq_mhz, setup.layout
    need_cov = dcfg.min_sky_efficiency > 0 and dcfg.optimizer == "fast"
    sky_cov = sky_covariance_for(cfg, layout, freq, setup.element) if need_cov else None
    sens = _constraints(cfg, setup, sky_cov)
    pre, eta_pen = _pre_pruned(cfg, layout)
    t_setup = time.perf_counter() - t_start
    ckpt = DesignCheckpoint(outdir, design_key(cfg), len(freq), layout.n_free)
    t0 = time.perf_counter()
    solve_channels(setup, dcfg, ckpt, eta=eta_pen, sens=sens, progress=progress)
    t_channels = time.perf_counter() - t0
    thetas, joint_info, t_joint = ckpt.theta.copy(), {}, 0.0
    if coupling_of(dcfg) == "joint" and len(freq) > 1:
        tj = time.perf_counter()
        thetas, joint_info = refine_joint(setup, dcfg, ckpt, sens)
        t_joint = time.perf_counter() - tj
    weights = layout.expand(thetas)
    coupling = coupling_of(dcfg)
    designed = DesignProduct(
        freq_mhz=freq, weights=weights, x_m=layout.x_m, y_m=layout.y_m,
        kept=np.ones(layout.n_antennas, bool), eta_max=np.full(len(freq), np.nan),
        p=layout.p, q=layout.q,
        objective=np.array([p.objective(t) for p, t in zip(setup.problems, thetas)]),
        max_dev_db=np.array([p.max_dev_db(t, dcfg.main_lobe_db)
                             for p, t in zip(setup.problems, thetas)]),
        weight_change=weight_change(weights), layout=layout.kind, size=layout.size,
        spacing_m=layout.spacing_m,
        optimizer=dcfg.optimizer if dcfg.optimizer != "fast" else f"fast/{coupling}",
        settings=_settings(cfg, setup, weights, joint_info))
    tp = time.perf_counter()
    product = prune_design(cfg, designed, outcome=pre, element=setup.element, sky_cov=sky_cov,
                           custom_element=element is not None).product
    timings = {"total_s": time.perf_counter() - t_start, "setup_s": t_setup,
               "channels_s": t_channels, "joint_s": t_joint,
               "prune_eta_s": time.perf_counter() - tp,
               "per_channel_s": ckpt.info[:, 1].tolist(),
               "per_channel_nfev": ckpt.info[:, 2].tolist()}
    return product.replace(timings=timings)


def check_design_matches(product: DesignProduct, cfg: AnalysisConfig) -> None:
    """Raise unless ``product`` was made for the layout and channels of ``cfg``.

    Raises
    ------
    ConfigError
        Naming the first mismatch (layout kind, grid size, spacing, number of antennas,
        positions or frequency channels).
    """
    acfg = cfg.array
    src = cfg.design.file or "design.nc"
    if product.layout != acfg.layout:
        raise ConfigError("array.layout", acfg.layout,
                          f"{product.layout!r}, the layout of {src}")
    if acfg.layout in ("grid", "grid_free", "line"):
        if product.size != acfg.size:
            raise ConfigError("array.size", acfg.size, f"{product.size}, the grid size of {src}")
        if not np.isclose(product.spacing_m, acfg.spacing_m):
            raise ConfigError("array.spacing_m", acfg.spacing_m,
                              f"{product.spacing_m} m, the spacing of {src}")
    if acfg.layout == "random_circle" and product.n_antennas != acfg.n_antennas:
        raise ConfigError("array.n_antennas", acfg.n_antennas,
                          f"{product.n_antennas}, the number of antennas in {src}")
    layout = make_layout(acfg)
    if layout.n_antennas != product.n_antennas or not (
            np.allclose(layout.x_m, product.x_m, atol=1e-6)
            and np.allclose(layout.y_m, product.y_m, atol=1e-6)):
        raise ConfigError("array", acfg.layout, f"the antenna positions stored in {src}")
    freq = cfg.freqs.grid()
    if freq.shape != product.freq_mhz.shape or not np.allclose(freq, product.freq_mhz):
        raise ConfigError("freqs", f"{freq.min():g}-{freq.max():g} MHz ({freq.size} channels)",
                          f"the channels of {src}: {product.freq_mhz.min():g}-"
                          f"{product.freq_mhz.max():g} MHz ({product.freq_mhz.size} channels)")


def chromaticity_check(cfg: AnalysisConfig, product: DesignProduct,
                       element: Beam | None = None, *,
                       degrees: tuple[int, ...] = (3, 7)) -> dict[str, Any]:
    """Log-polynomial residuals of the simulated 24 h spectrum, array against element alone.

    The sky (``[sky]``), the site latitude (``[site]``) and the 24 h drift-scan average of the
    simulator (:func:`eorinfer.drift.average.drift_average`) are used with (a) the designed
    station beam (:class:`eorinfer.beam.station.StationBeam` with the product's weights) and
    (b) the element alone; each spectrum is fitted by a degree-n polynomial in
    (ln nu, ln T) and the rms of T - exp(poly) is reported.

    Parameters
    ----------
    cfg : AnalysisConfig
    product : DesignProduct
    element : Beam, optional
        Element pattern (default: ``beam.element``).
    degrees : tuple of int
        Polynomial degrees.

    Returns
    -------
    dict
        ``{"array": {"3": rms_K, "7": rms_K}, "element": {...}, "sky": label}``.
    """
    from eorinfer.beam.station import StationBeam
    from eorinfer.drift.average import drift_average
    from eorinfer.foreground.chromaticity import residual_rms
    from eorinfer.sky.factory import make_sky

    elem = element if element is not None else element_beam(cfg)
    sky = make_sky(cfg.sky)
    station = StationBeam(elem, product.x_m, product.y_m, product.weights, product.freq_mhz)
    out: dict[str, Any] = {"sky": getattr(sky, "label", "sky"),
                           "latitude_deg": cfg.site.latitude_deg}
    for name, beam in (("array", station), ("element", elem)):
        t = drift_average(beam, sky, product.freq_mhz, cfg.site.latitude_deg)
        out[name] = {str(d): v for d, v in residual_rms(product.freq_mhz, t, degrees).items()}
    return out
