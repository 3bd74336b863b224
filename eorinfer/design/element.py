"""The element pattern of a design: ``beam.element``, rotated about the zenith if asked."""

from __future__ import annotations

import dataclasses

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config import AnalysisConfig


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


def element_beam(cfg: AnalysisConfig) -> Beam:
    """The element pattern of the design: ``beam.element`` built by the beam factory.

    Rotated about the zenith by ``array.element_rotation_deg`` when that is non-zero.
    """
    from eorinfer.beam.factory import make_element

    elem = make_element(dataclasses.replace(cfg.beam, kind=cfg.beam.element))
    angle = float(getattr(cfg.array, "element_rotation_deg", 0.0))
    return RotatedElement(elem, angle) if angle % 360 else elem
