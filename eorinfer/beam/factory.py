"""Build the beam a configuration asks for (``[beam]`` section).

The built-in element kinds register themselves in :data:`eorinfer.utils.registry.beams` here; a
plug-in beam (a :class:`~eorinfer.beam.base.Beam` subclass named by ``"package.module:Name"``
or an ``eorinfer.beams`` entry point) is built with ``cls.from_config(beam_config)`` when it
has that class method, else ``cls()``, and checked against :func:`check_beam_contract`.
"""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam, IsotropicBeam
from eorinfer.beam.base import Beam
from eorinfer.config.simulate import BeamConfig
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import beams

if TYPE_CHECKING:
    from eorinfer.products.design import DesignProduct

ELEMENT_KINDS = ("gaussian", "dipole", "halfwave_dipole", "isotropic", "lpda", "file",
                 "embedded")
"""Built-in single-element kinds (``station`` combines one of them with a design's weights)."""


def _gaussian(bcfg: BeamConfig) -> Beam:
    return GaussianBeam(bcfg.theta_b_deg, bcfg.ref_freq_mhz, bcfg.width_index)


def _isotropic(bcfg: BeamConfig) -> Beam:
    return IsotropicBeam()


def _dipole(bcfg: BeamConfig) -> Beam:
    return DipoleBeam(bcfg.dipole_length_m, bcfg.height_m)


def _halfwave_dipole(bcfg: BeamConfig) -> Beam:
    return DipoleBeam(None, bcfg.height_m)


def _file(bcfg: BeamConfig) -> Beam:
    if bcfg.file is None:
        raise ConfigError("beam.file", None, "a beam-cube FITS path when the beam kind is 'file'")
    from eorinfer.beam.cube import CubeBeam

    return CubeBeam.from_fits(bcfg.file)


def _lpda(bcfg: BeamConfig) -> Beam:
    from eorinfer.beam.lpda import LPDABeam  # NEC engine: imported only when asked for

    return LPDABeam.from_config(bcfg)


def _embedded(bcfg: BeamConfig) -> Beam:
    if bcfg.embedded_k == 1:  # no coupling: exactly the isolated LPDA (products unchanged)
        return _lpda(bcfg)
    from eorinfer.beam.embedded import EmbeddedElementBeam

    return EmbeddedElementBeam.from_config(bcfg)


_BUILDERS = {"gaussian": _gaussian, "dipole": _dipole, "halfwave_dipole": _halfwave_dipole,
             "isotropic": _isotropic, "lpda": _lpda, "file": _file, "embedded": _embedded}
for _kind in ELEMENT_KINDS:
    beams.register(_kind, _BUILDERS[_kind], builtin=True)
beams.register("station", "eorinfer.beam.station:StationBeam", builtin=True)

PROBE_FREQ_MHZ = np.array([50.0, 75.0, 100.0])
"""Frequencies (MHz) of the probe call that checks a plug-in beam's contract."""

PROBE_DIRECTIONS = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8],
                             [0.0, 0.0, -1.0]])
"""Topocentric unit vectors (east, north, up) of the probe call: zenith, two at 36.9 deg
zenith angle, nadir (must give zero)."""


def build_plugin_beam(cls: Any, bcfg: BeamConfig) -> Beam:
    """A plug-in beam: ``cls.from_config(bcfg)`` when the class has it, else ``cls()``."""
    make = getattr(cls, "from_config", None)
    return make(bcfg) if callable(make) else cls()


def check_beam_contract(obj: Any, key: str, name: str) -> None:
    """Raise :class:`ConfigError` unless ``obj`` is a working :class:`Beam` class.

    It must subclass :class:`Beam`, build (see :func:`build_plugin_beam`, with the default
    ``[beam]`` settings), and give a finite, non-negative power of shape (n_freq, n_dir) on
    :data:`PROBE_FREQ_MHZ` x :data:`PROBE_DIRECTIONS`, zero below the horizon.
    """
    what = "a subclass of eorinfer.beam.base.Beam"
    if not (isinstance(obj, type) and issubclass(obj, Beam)):
        raise ConfigError(key, name, f"{what} (got {type(obj).__name__} {obj!r})")
    if getattr(obj, "__abstractmethods__", ()):
        raise ConfigError(key, name, f"{what} with a method power(freq_mhz, n) (missing)")
    try:
        power = np.asarray(build_plugin_beam(obj, BeamConfig()).power(PROBE_FREQ_MHZ,
                                                                      PROBE_DIRECTIONS), float)
    except Exception as exc:  # noqa: BLE001 - the plug-in's failure is reported
        raise ConfigError(key, name, f"{what} whose power(freq_mhz, n) runs "
                          f"({type(exc).__name__}: {exc})") from exc
    want = (PROBE_FREQ_MHZ.size, PROBE_DIRECTIONS.shape[0])
    if power.shape != want:
        raise ConfigError(key, name, f"{what} whose power(freq_mhz, n) has shape (n_freq, "
                          f"n_dir) = {want} (got {power.shape})")
    if not np.all(np.isfinite(power)) or np.any(power < 0) or np.any(power[:, -1] != 0):
        raise ConfigError(key, name, f"{what} whose power is finite, >= 0 and zero below the "
                          "horizon")


beams.set_contract(check_beam_contract)


def make_element(bcfg: BeamConfig, kind: str | None = None) -> Beam:
    """A single-element beam of kind ``kind`` (default ``bcfg.kind``).

    Parameters
    ----------
    bcfg : BeamConfig
        The beam settings (``theta_b_deg``, ``ref_freq_mhz``, ``width_index``, ``height_m``,
        ``dipole_length_m``, ``file``, ``lpda_*``, ``cache_dir``).
    kind : str, optional
        One of ``ELEMENT_KINDS``, a registered name, an ``eorinfer.beams`` entry-point name or
        ``"package.module:Name"`` of a :class:`Beam` subclass.

    Returns
    -------
    Beam
    """
    kind = bcfg.kind if kind is None else kind
    key = "beam.kind" if kind == bcfg.kind else "beam.element"
    if kind == "station":
        raise ConfigError(key, kind, f"one of {ELEMENT_KINDS} or 'package.module:Name'")
    target = beams.load(kind, key)
    if beams.is_builtin(kind):
        return target(bcfg)
    return build_plugin_beam(target, bcfg)


def build_beam(bcfg: BeamConfig, design: DesignProduct | None = None,
               design_file: str | os.PathLike[str] | None = None) -> Beam:
    """The beam a ``[beam]`` section describes.

    Parameters
    ----------
    bcfg : BeamConfig
        With ``kind == "station"`` the element is ``bcfg.element`` and the weights come from
        ``design``, else from the design.nc ``design_file`` names
        (:func:`eorinfer.products.design.read_design`); any other kind is a single element
        (:func:`make_element`).
    design : DesignProduct, optional
        The design product of a station beam.
    design_file : path, optional
        The design.nc of a station beam when ``design`` is not given (``design.file``).

    Returns
    -------
    Beam

    Raises
    ------
    ConfigError
        For a station beam without a design, or whose element is ``station`` again.
    """
    if bcfg.kind != "station":
        return make_element(bcfg)
    if design is None:
        if not design_file:
            raise ConfigError("design.file", None, "a design.nc path when beam.kind = 'station' "
                              "(the design product the station weights come from)")
        from eorinfer.products.design import read_design

        design = read_design(design_file)
    if bcfg.element == "station":
        raise ConfigError("beam.element", bcfg.element,
                          f"one of {ELEMENT_KINDS} or 'package.module:Name'")
    from eorinfer.beam.station import StationBeam

    element = make_element(dataclasses.replace(bcfg, kind=bcfg.element))
    return StationBeam.from_design(design, element)
