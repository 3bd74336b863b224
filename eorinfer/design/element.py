"""The element pattern of a design: ``beam.element``, rotated about the zenith if asked."""

from __future__ import annotations

import dataclasses

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config.simulate import BeamConfig


class RotatedElement(Beam):
    """An element pattern rotated about the zenith by ``angle_deg`` (east towards north).

    P_rot(n) = P(R^-1 n), with R the rotation by ``angle_deg`` about the vertical axis.

    Parameters
    ----------
    element : Beam
    angle_deg : float
    """

    def __init__(self, element: Beam, angle_deg: float) -> None:
        self.element = element
        self.angle_deg = float(angle_deg)
        self.label = f"{getattr(element, 'label', 'element')} rotated by {angle_deg:g} deg"

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power of the rotated element, shape (n_freq, n_dir)."""
        a = np.deg2rad(self.angle_deg)
        c, s = np.cos(a), np.sin(a)
        n = np.asarray(n, float)
        back = np.stack([c * n[:, 0] + s * n[:, 1], -s * n[:, 0] + c * n[:, 1], n[:, 2]], 1)
        return self.element.power(freq_mhz, back)


def design_element(bcfg: BeamConfig, rotation_deg: float = 0.0) -> Beam:
    """The element pattern of the design: ``bcfg.element`` built by the beam factory.

    Parameters
    ----------
    bcfg : BeamConfig
        The ``[beam]`` section; its ``element`` kind (and the element settings) is built.
    rotation_deg : float
        Rotation about the zenith (east towards north), deg (``array.element_rotation_deg``);
        the element is returned unrotated when it is a multiple of 360.

    Returns
    -------
    Beam

    Raises
    ------
    ConfigError
        A rotation of an element with a field per antenna (the embedded LPDA): its NEC
        neighbourhoods are built of unrotated LPDAs, so rotating the pattern afterwards would
        not be the rotated array's coupling.
    """
    from eorinfer.beam.factory import make_element
    from eorinfer.errors import ConfigError

    elem = make_element(dataclasses.replace(bcfg, kind=bcfg.element))
    angle = float(rotation_deg)
    if angle % 360 and getattr(elem, "per_antenna_fields", False):
        raise ConfigError("array.element_rotation_deg", rotation_deg,
                          "0 with beam.element = 'embedded' (its NEC neighbourhoods are "
                          "unrotated LPDAs)")
    return RotatedElement(elem, angle) if angle % 360 else elem
