"""Design driver: a setup and resolved settings in, a design product out.

:func:`design_array` takes the setup (:func:`eorinfer.design.setup.make_setup`), optimises the
weights of every channel (IDFT, PSO or the fast optimiser, see ``design.optimizer`` and
``design.coupling``, :mod:`eorinfer.design.channels`), then prunes redundant baselines and
fills eta_max and the exact noise (:func:`eorinfer.design.pruned.prune_product`), and returns
the product (:class:`~eorinfer.products.design.DesignProduct`). With ``outdir`` it checkpoints
every finished channel to ``design_checkpoint.npz`` (atomically,
:mod:`eorinfer.design.checkpoint`), so a killed run resumes without redoing them. The
configuration layer's :func:`eorinfer.pipeline.assemble_design.run_design` resolves a
configuration into :class:`DesignInputs` and the setup and calls it.

Channel coupling (``design.coupling``, fast optimiser): ``independent``, ``warm_start`` or
``joint`` (default: the warm-start solutions refined jointly on Legendre polynomials of
frequency, so the weights and the beam vary smoothly with frequency; DESIGN.md, "A lesson
from probing the design").
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config.core import to_dict
from eorinfer.config.design import ArrayConfig, DesignConfig, PruneConfig
from eorinfer.config.simulate import FreqsConfig, SkyConfig
from eorinfer.design.channels import coupling_of, refine_joint, solve_channels
from eorinfer.design.checkpoint import CHECKPOINT, DesignCheckpoint, design_key
from eorinfer.design.exact_noise import sky_covariance_for
from eorinfer.design.layouts import Layout
from eorinfer.design.optimise import EtaPenalty, SensitivityConstraint
from eorinfer.design.pruned import PruneOutcome, PruneSpec, kept_antennas, prune_product
from eorinfer.design.setup import NORMALISATION, DesignSetup
from eorinfer.design.sky_covariance import ExactNoiseInputs
from eorinfer.products.design import DesignProduct

__all__ = ["CHECKPOINT", "NORMALISATION", "DesignInputs", "chromaticity_residuals",
           "design_array", "weight_change"]


@dataclass(frozen=True)
class DesignInputs:
    """The settings a design run reads (resolved from a configuration).

    Attributes
    ----------
    freqs : FreqsConfig
        The ``[freqs]`` section (for the checkpoint key; the channels are the setup's).
    array : ArrayConfig
        The ``[array]`` section (recorded in the product, keyed in the checkpoint).
    design : DesignConfig
        The ``[design]`` section (optimiser, coupling, constraints).
    prune : PruneConfig
        The ``[prune]`` section.
    noise : ExactNoiseInputs
        Sky, site, beam and receiver settings of the exact noise and the sky constraint.
    """

    freqs: FreqsConfig
    array: ArrayConfig
    design: DesignConfig
    prune: PruneConfig
    noise: ExactNoiseInputs

    def key(self) -> str:
        """The checkpoint key (:func:`eorinfer.design.checkpoint.design_key`)."""
        n = self.noise
        return design_key(self.freqs, self.array, self.design, n.beam, n.sky, n.site)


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


def _constraints(dcfg: DesignConfig, setup: DesignSetup, sky_cov: FloatArray | None
                 ) -> list[SensitivityConstraint | None]:
    """The sky-efficiency constraint of every channel (``design.min_sky_efficiency``)."""
    if sky_cov is None:
        return [None] * len(setup.freq_mhz)
    full = _full_covariance(setup.layout, sky_cov)
    return [SensitivityConstraint.from_covariance(setup.layout, full[i], dcfg.min_sky_efficiency)
            for i in range(len(setup.freq_mhz))]


def _pre_pruned(inputs: DesignInputs, layout: Layout) -> tuple[PruneOutcome | None,
                                                                EtaPenalty | None]:
    """Antennas chosen before the weights (weight-independent strategies) and the penalty."""
    if not inputs.design.eta_penalty > 0:
        return None, None
    pre = None
    if inputs.prune.strategy in ("greedy", "search"):  # weight-independent: prune first
        pre = kept_antennas(layout.p, layout.q, PruneSpec.from_config(inputs.prune),
                            n_ant=layout.n_antennas)
    return pre, EtaPenalty.from_layout(layout, None if pre is None else pre.kept)


def _settings(inputs: DesignInputs, setup: DesignSetup, weights: FloatArray,
              joint_info: dict[str, Any]) -> dict[str, Any]:
    coupling = coupling_of(inputs.design)
    return {"array": to_dict(inputs.array), "design": to_dict(inputs.design), **setup.settings(),
            "coupling": coupling, "joint": joint_info,
            # w_ref = 1 is a gauge; a huge max |w| flags an optimum with w_ref -> 0
            # (superdirective weights that are fragile against gain errors)
            "max_abs_weight": np.abs(weights).max(axis=1).tolist(),
            "sweep": inputs.design.sweep if coupling in ("warm_start", "joint") else None,
            "sky_for_exact_noise": inputs.noise.sky.map or "analytic",
            "latitude_deg": inputs.noise.site.latitude_deg}


def design_array(setup: DesignSetup, inputs: DesignInputs, *, progress: bool = False,
                 outdir: str | Path | None = None, custom_element: bool = False,
                 started: float | None = None) -> DesignProduct:
    """Design the antenna weights of every channel of ``setup``.

    Parameters
    ----------
    setup : DesignSetup
        Channels, layout, element and per-channel problems
        (:func:`eorinfer.design.setup.make_setup`).
    inputs : DesignInputs
        Uses ``design``, ``prune`` and, for the sky constraint, the exact noise and the
        record, ``noise``, ``array`` and ``freqs``.
    progress : bool
        Print one line per finished channel on stderr.
    outdir : path, optional
        Folder for the resume checkpoint (``design_checkpoint.npz``).
    custom_element : bool
        Whether ``setup.element`` differs from the configured ``beam.element`` (the pruned
        product records it, :func:`eorinfer.design.pruned.prune_key`).
    started : float, optional
        ``time.perf_counter()`` when the caller began (the setup's time counts in the
        timings); default now.

    Returns
    -------
    DesignProduct
        weights (freq, antenna) with w_ref = 1, layout, kept antennas, eta_max and the exact
        noise of the kept set, per-channel objective and max_dev_db, settings, timings.
    """
    t_start = time.perf_counter() if started is None else started
    dcfg = inputs.design
    freq, layout = setup.freq_mhz, setup.layout
    need_cov = dcfg.min_sky_efficiency > 0 and dcfg.optimizer == "fast"
    sky_cov = (sky_covariance_for(inputs.noise, layout, freq, setup.element) if need_cov
               else None)
    sens = _constraints(dcfg, setup, sky_cov)
    pre, eta_pen = _pre_pruned(inputs, layout)
    t_setup = time.perf_counter() - t_start
    ckpt = DesignCheckpoint(outdir, inputs.key(), len(freq), layout.n_free)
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
        settings=_settings(inputs, setup, weights, joint_info))
    tp = time.perf_counter()
    product = prune_product(inputs.noise, designed, PruneSpec.from_config(inputs.prune),
                            outcome=pre, element=setup.element, sky_cov=sky_cov,
                            custom_element=custom_element).product
    timings = {"total_s": time.perf_counter() - t_start, "setup_s": t_setup,
               "channels_s": t_channels, "joint_s": t_joint,
               "prune_eta_s": time.perf_counter() - tp,
               "per_channel_s": ckpt.info[:, 1].tolist(),
               "per_channel_nfev": ckpt.info[:, 2].tolist()}
    return product.replace(timings=timings)


def chromaticity_residuals(sky: SkyConfig, latitude_deg: float, product: DesignProduct,
                           element: Beam, *,
                           degrees: tuple[int, ...] = (3, 7)) -> dict[str, Any]:
    """Log-polynomial residuals of the simulated 24 h spectrum, array against element alone.

    The sky (``sky``), the site latitude and the 24 h drift-scan average of the simulator
    (:func:`eorinfer.drift.average.drift_average`) are used with (a) the designed station
    beam (:class:`eorinfer.beam.station.StationBeam` with the product's weights) and (b) the
    element alone; each spectrum is fitted by a degree-n polynomial in (ln nu, ln T) and the
    rms of T - exp(poly) is reported.

    Parameters
    ----------
    sky : SkyConfig
        The ``[sky]`` section.
    latitude_deg : float
        Site latitude, deg.
    product : DesignProduct
    element : Beam
        Element pattern.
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

    sky_model = make_sky(sky)
    station = StationBeam(element, product.x_m, product.y_m, product.weights, product.freq_mhz)
    out: dict[str, Any] = {"sky": getattr(sky_model, "label", "sky"),
                           "latitude_deg": latitude_deg}
    for name, beam in (("array", station), ("element", element)):
        t = drift_average(beam, sky_model, product.freq_mhz, latitude_deg)
        out[name] = {str(d): v for d, v in residual_rms(product.freq_mhz, t, degrees).items()}
    return out
