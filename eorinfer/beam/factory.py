"""Build the beam a configuration asks for (``[beam]`` section)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam, IsotropicBeam
from eorinfer.beam.base import Beam
from eorinfer.config.simulate import BeamConfig
from eorinfer.errors import ConfigError

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.products.design import DesignProduct

ELEMENT_KINDS = ("gaussian", "dipole", "halfwave_dipole", "isotropic", "lpda", "file")


def make_element(bcfg: BeamConfig, kind: str | None = None) -> Beam:
    """A single-element beam of kind ``kind`` (default ``bcfg.kind``).

    Parameters
    ----------
    bcfg : BeamConfig
        The beam settings (``theta_b_deg``, ``ref_freq_mhz``, ``width_index``, ``height_m``,
        ``dipole_length_m``, ``file``, ``lpda_*``, ``cache_dir``).
    kind : str, optional
        One of ``ELEMENT_KINDS``.

    Returns
    -------
    Beam
    """
    kind = bcfg.kind if kind is None else kind
    if kind == "gaussian":
        return GaussianBeam(bcfg.theta_b_deg, bcfg.ref_freq_mhz, bcfg.width_index)
    if kind == "isotropic":
        return IsotropicBeam()
    if kind == "dipole":
        return DipoleBeam(bcfg.dipole_length_m, bcfg.height_m)
    if kind == "halfwave_dipole":
        return DipoleBeam(None, bcfg.height_m)
    if kind == "file":
        if bcfg.file is None:
            raise ConfigError("beam.file", None, "a beam-cube FITS path when the beam kind is "
                              "'file'")
        from eorinfer.beam.cube import CubeBeam

        return CubeBeam.from_fits(bcfg.file)
    if kind == "lpda":
        from eorinfer.beam.lpda import LPDABeam  # NEC engine: imported only when asked for

        return LPDABeam.from_config(bcfg)
    raise ConfigError("beam.kind" if kind == bcfg.kind else "beam.element", kind,
                      f"one of {ELEMENT_KINDS}")


def make_beam(cfg: AnalysisConfig | BeamConfig, design: DesignProduct | None = None) -> Beam:
    """The beam of an analysis configuration.

    Parameters
    ----------
    cfg : AnalysisConfig or BeamConfig
        With ``beam.kind == "station"`` the element is ``beam.element`` and the weights come
        from ``design``, else from the design.nc ``design.file`` names
        (:func:`eorinfer.products.design.read_design`).
    design : DesignProduct, optional
        The design product of a station beam.

    Returns
    -------
    Beam
    """
    bcfg = cfg if isinstance(cfg, BeamConfig) else cfg.beam
    if bcfg.kind != "station":
        return make_element(bcfg)
    if design is None:
        path = None if isinstance(cfg, BeamConfig) else cfg.design.file
        if not path:
            raise ConfigError("design.file", None, "a design.nc path when beam.kind = 'station' "
                              "(the key that replaces the deprecated beam.design)")
        from eorinfer.products.design import read_design

        design = read_design(path)
    if bcfg.element == "station" or bcfg.element not in ELEMENT_KINDS:
        raise ConfigError("beam.element", bcfg.element, f"one of {ELEMENT_KINDS}")
    from eorinfer.beam.station import StationBeam

    element = make_element(dataclasses.replace(bcfg, kind=bcfg.element))
    return StationBeam.from_design(design, element)
