"""Configuration -> design objects: the one place the design side reads an ``AnalysisConfig``.

Below :mod:`eorinfer.pipeline` the design code takes resolved sections and objects
(:class:`~eorinfer.design.sky_covariance.ExactNoiseInputs`,
:class:`~eorinfer.design.run.DesignInputs`, a :class:`~eorinfer.beam.base.Beam`, a
:class:`~eorinfer.products.design.DesignProduct`); the functions here resolve a configuration
into those and call it, for the pipeline stages, the CLI, benchmarks, notebooks and tests:

- :func:`element_beam`, :func:`make_beam`: the element pattern of the design and the
  configured beam (a station beam reads the ``design.file`` it needs);
- :func:`build_setup`, :func:`run_design`: the design's setup and the whole design run;
- :func:`prune_design`: prune a design and fill its eta_max and exact noise;
- :func:`check_design_matches`, :func:`check_design_for`: a design product against the
  configured array and channels (a ``ConfigError`` for the design driver, a one-line
  ``InputError`` for a ``design.file``);
- :func:`chromaticity_check`: the log-polynomial residuals of the designed station beam;
- :func:`noise_inputs`, :func:`design_inputs`: the resolved settings themselves.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.errors import ConfigError, InputError

if TYPE_CHECKING:  # the design modules are imported when a function needs them
    from eorinfer._typing import FloatArray
    from eorinfer.beam.base import Beam
    from eorinfer.config import AnalysisConfig
    from eorinfer.design.pruned import PrunedDesign, PruneOutcome, PruneSpec
    from eorinfer.design.run import DesignInputs
    from eorinfer.design.setup import DesignSetup
    from eorinfer.design.sky_covariance import ExactNoiseInputs
    from eorinfer.products.design import DesignProduct

__all__ = ["build_setup", "check_design_for", "check_design_matches", "chromaticity_check",
           "design_inputs", "element_beam", "make_beam", "noise_inputs", "prune_design",
           "run_design"]


def noise_inputs(cfg: AnalysisConfig) -> ExactNoiseInputs:
    """The settings of the exact noise of ``cfg``.

    ``[sky]``, ``[site]``, ``[beam]``, ``[noise]``, ``design.nside``,
    ``design.noise_lst_bins`` and ``array.element_rotation_deg``.
    """
    from eorinfer.design.sky_covariance import ExactNoiseInputs

    return ExactNoiseInputs.from_sections(cfg.sky, cfg.site, cfg.beam, cfg.noise, cfg.design,
                                          cfg.array)


def design_inputs(cfg: AnalysisConfig) -> DesignInputs:
    """The settings of a design run of ``cfg``.

    ``[freqs]``, ``[array]``, ``[design]``, ``[prune]`` and :func:`noise_inputs`.
    """
    from eorinfer.design.run import DesignInputs

    return DesignInputs(freqs=cfg.freqs, array=cfg.array, design=cfg.design, prune=cfg.prune,
                        noise=noise_inputs(cfg))


def element_beam(cfg: AnalysisConfig) -> Beam:
    """The element pattern of the design: ``beam.element`` built by the beam factory.

    Rotated about the zenith by ``array.element_rotation_deg`` when that is non-zero
    (:func:`eorinfer.design.element.design_element`).
    """
    from eorinfer.design.element import design_element

    _check_embedded(cfg)
    return design_element(cfg.beam, cfg.array.element_rotation_deg)


def _check_embedded(cfg: AnalysisConfig) -> None:
    """An embedded element's grid is the array's (``check_embedded_array``)."""
    if cfg.beam.element == "embedded":
        from eorinfer.beam.embedded import check_embedded_array

        check_embedded_array(cfg.beam, cfg.array)


def make_beam(cfg: AnalysisConfig, design: DesignProduct | None = None) -> Beam:
    """The beam of an analysis configuration.

    Parameters
    ----------
    cfg : AnalysisConfig
        With ``beam.kind == "station"`` the element is ``beam.element`` and the weights come
        from ``design``, else from the design.nc ``design.file`` names
        (:func:`eorinfer.products.design.read_design`).
    design : DesignProduct, optional
        The design product of a station beam.

    Returns
    -------
    Beam
        :func:`eorinfer.beam.factory.build_beam` of ``cfg.beam``, the design and
        ``design.file``.
    """
    from eorinfer.beam.factory import build_beam

    if cfg.beam.kind == "station":
        _check_embedded(cfg)
    return build_beam(cfg.beam, design, cfg.design.file)


def build_setup(cfg: AnalysisConfig, element: Beam | None = None) -> DesignSetup:
    """Layout, element, pixels and per-channel problems of ``cfg`` (no optimisation).

    :func:`eorinfer.design.setup.make_setup` of ``freqs``, ``[array]``, ``[design]`` and
    ``element`` (default :func:`element_beam`, built once the channels and the layout are
    checked).
    """
    from eorinfer.design.setup import make_setup

    elem: Any = element if element is not None else (lambda: element_beam(cfg))
    return make_setup(cfg.freqs.grid(), cfg.array, cfg.design, elem)


def run_design(cfg: AnalysisConfig, *, progress: bool = False,
               outdir: str | Path | None = None, element: Beam | None = None) -> DesignProduct:
    """Design the antenna weights of every channel of ``cfg``.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``freqs``, ``array``, ``design``, ``beam.element`` (and ``beam.*`` element
        settings) and ``prune``. With ``design.file`` set, that design.nc is read, checked
        against the configuration (:func:`check_design_matches`) and returned instead.
    progress : bool
        Print one line per finished channel on stderr.
    outdir : path, optional
        Folder for the resume checkpoint (``design_checkpoint.npz``).
    element : Beam, optional
        Element pattern to use instead of the one ``beam.element`` describes.

    Returns
    -------
    DesignProduct
        :func:`eorinfer.design.run.design_array` of :func:`build_setup` and
        :func:`design_inputs`.
    """
    if cfg.design.file:
        from eorinfer.products.design import read_design

        product = read_design(cfg.design.file)
        check_design_matches(product, cfg)
        return product
    from eorinfer.design.run import design_array

    t_start = time.perf_counter()
    setup = build_setup(cfg, element)
    return design_array(setup, design_inputs(cfg), progress=progress, outdir=outdir,
                        custom_element=element is not None, started=t_start)


def prune_design(cfg: AnalysisConfig, product: DesignProduct, spec: PruneSpec | None = None,
                 *, outcome: PruneOutcome | None = None, element: Beam | None = None,
                 sky_cov: FloatArray | None = None, custom_element: bool | None = None,
                 reuse: bool = True) -> PrunedDesign:
    """Prune a design, then fill eta_max and the exact noise of the kept antennas.

    :func:`eorinfer.design.pruned.prune_product` with :func:`noise_inputs` and ``spec``
    (default ``PruneSpec.from_config(cfg.prune)``); the other arguments are passed on.
    """
    from eorinfer.design.pruned import PruneSpec, prune_product

    spec = spec if spec is not None else PruneSpec.from_config(cfg.prune)
    return prune_product(noise_inputs(cfg), product, spec, outcome=outcome, element=element,
                         sky_cov=sky_cov, custom_element=custom_element, reuse=reuse)


def chromaticity_check(cfg: AnalysisConfig, product: DesignProduct,
                       element: Beam | None = None, *,
                       degrees: tuple[int, ...] = (3, 7)) -> dict[str, Any]:
    """Log-polynomial residuals of the simulated 24 h spectrum, array against element alone.

    :func:`eorinfer.design.run.chromaticity_residuals` with ``[sky]``,
    ``site.latitude_deg`` and ``element`` (default :func:`element_beam`).

    Returns
    -------
    dict
        ``{"array": {"3": rms_K, "7": rms_K}, "element": {...}, "sky": label}``.
    """
    from eorinfer.design.run import chromaticity_residuals

    elem = element if element is not None else element_beam(cfg)
    return chromaticity_residuals(cfg.sky, cfg.site.latitude_deg, product, elem,
                                  degrees=degrees)


def check_design_matches(product: DesignProduct, cfg: AnalysisConfig) -> None:
    """Raise unless ``product`` was made for the layout and channels of ``cfg``.

    Raises
    ------
    ConfigError
        Naming the first mismatch (layout kind, grid size, spacing, number of antennas,
        positions or frequency channels).
    """
    from eorinfer.design.layouts import make_layout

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


def _mismatch(src: str, key: str, theirs: Any, ours: Any, what: str) -> InputError:
    return InputError(f"design.file {src} was made for another {what}: its {key} is {theirs}, "
                      f"the configuration's {key} = {ours}; set {key} = {theirs} or design "
                      "again for this configuration")


def check_design_for(product: DesignProduct, cfg: AnalysisConfig, src: str | os.PathLike[str],
                     *, cover: bool = False) -> None:
    """Raise unless ``product`` is a design of the configured array and channels.

    Parameters
    ----------
    product : DesignProduct
    cfg : AnalysisConfig
        Its ``array`` (layout, size, spacing_m, n_antennas) and ``freqs`` are compared.
    src : path
        The file's name, for the message.
    cover : bool
        A measured spectrum is fitted: its channels, not ``freqs``, are checked later (the
        design must cover them); else the channels must be those of ``freqs``.

    Raises
    ------
    InputError
        One line naming the setting, the file's value and the configuration's value.
    """
    a, s = cfg.array, str(src)
    if product.layout != a.layout:
        raise _mismatch(s, "array.layout", repr(product.layout), repr(a.layout), "layout")
    if a.layout in ("grid", "grid_free", "line"):
        if product.size != a.size:
            raise _mismatch(s, "array.size", product.size, a.size,
                            f"array ({product.n_antennas} antennas)")
        if not np.isclose(product.spacing_m, a.spacing_m):
            raise _mismatch(s, "array.spacing_m", f"{product.spacing_m:g}",
                            f"{a.spacing_m:g}", "array")
    elif a.layout == "random_circle" and product.n_antennas != a.n_antennas:
        raise _mismatch(s, "array.n_antennas", product.n_antennas, a.n_antennas, "array")
    f = cfg.freqs
    n = int(np.floor((f.stop_mhz - f.start_mhz) / f.step_mhz + 1e-9)) + 1
    have = np.asarray(product.freq_mhz, float)
    if have.size == 0:
        raise InputError(f"design.file {s} holds no channels")
    step = float(np.median(np.diff(have))) if have.size > 1 else f.step_mhz
    lo, hi = float(have.min()), float(have.max())
    if cover:  # the data decide the channels; read_observed checks they are covered
        return
    top = f.start_mhz + (n - 1) * f.step_mhz
    if not (np.isclose(lo, f.start_mhz) and np.isclose(hi, top)):
        raise _mismatch(s, "freqs.start_mhz / stop_mhz", f"{lo:g} / {hi:g} MHz",
                        f"{f.start_mhz:g} / {top:g} MHz", "band")
    if have.size != n:
        raise _mismatch(s, "freqs.step_mhz", f"{step:g} ({have.size} channels)",
                        f"{f.step_mhz:g} ({n} channels)", "channel grid")
