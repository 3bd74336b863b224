"""Target station beams P_hat(n) for the weight design (Eq. target_beam and user profiles).

Every target is normalised to 1 at the zenith, the same normalisation as the designed beam
in :mod:`eorinfer.design.objective`, and is frequency independent (that is the point).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError


def _zenith_angle(n: FloatArray) -> FloatArray:
    return np.arccos(np.clip(np.asarray(n, float)[..., 2], -1.0, 1.0))


@dataclass(frozen=True)
class GaussianTarget:
    """P_hat(theta) = exp(-theta^2 / (2 theta_b^2)) in zenith angle theta (Eq. target_beam).

    Attributes
    ----------
    theta_b_deg : float
        Width theta_b in degrees (> 0).
    """

    theta_b_deg: float = 15.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.theta_b_deg) and self.theta_b_deg > 0):
            raise ConfigError("design.theta_b_deg", self.theta_b_deg, "a width > 0 deg")

    @property
    def label(self) -> str:
        """Description stored in design.nc."""
        return f"gaussian(theta_b={self.theta_b_deg:g} deg)"

    def __call__(self, n: FloatArray) -> FloatArray:
        """Target power at directions ``n`` (shape (n_dir, 3)); returns shape (n_dir,)."""
        th = _zenith_angle(n)
        return np.exp(-0.5 * (th / np.deg2rad(self.theta_b_deg)) ** 2)


@dataclass(frozen=True)
class ProfileTarget:
    """An azimuthally symmetric target tabulated in zenith angle, linearly interpolated.

    Attributes
    ----------
    zenith_deg : ndarray, shape (n,)
        Increasing zenith angles in degrees, from 0.
    power : ndarray, shape (n,)
        Non-negative power; rescaled so that the value at the zenith is 1.
    """

    zenith_deg: FloatArray
    power: FloatArray

    def __post_init__(self) -> None:
        z = np.asarray(self.zenith_deg, float)
        pw = np.asarray(self.power, float)
        if z.ndim != 1 or z.shape != pw.shape or z.size < 2:
            raise InputError("design.target_file: need >= 2 rows of 'zenith_deg power'")
        if np.any(np.diff(z) <= 0) or z[0] != 0:
            raise InputError("design.target_file: zenith angles must start at 0 and increase")
        if np.any(pw < 0) or not pw[0] > 0:
            raise InputError("design.target_file: power must be >= 0 and > 0 at the zenith")

    @property
    def label(self) -> str:
        """Description stored in design.nc."""
        return f"profile({len(self.zenith_deg)} points)"

    def __call__(self, n: FloatArray) -> FloatArray:
        """Target power at directions ``n`` (shape (n_dir, 3)); returns shape (n_dir,)."""
        th = np.rad2deg(_zenith_angle(n))
        pw = np.asarray(self.power, float)
        return np.interp(th, self.zenith_deg, pw / pw[0], right=float(pw[-1] / pw[0]))


def read_profile(path: str | Path) -> ProfileTarget:
    """Read a two-column text file ``zenith_deg power`` into a :class:`ProfileTarget`."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"design.target_file {str(p)!r} does not exist")
    try:
        data = np.loadtxt(p, comments="#", ndmin=2)
    except ValueError as exc:
        raise InputError(f"design.target_file {str(p)!r}: not numeric columns ({exc})") from exc
    if data.shape[1] < 2:
        raise InputError(f"design.target_file {str(p)!r}: need two columns zenith_deg power")
    return ProfileTarget(data[:, 0], data[:, 1])


def make_target(design_cfg: object) -> GaussianTarget | ProfileTarget:
    """The target described by a :class:`~eorinfer.config.design.DesignConfig`."""
    if design_cfg.target == "gaussian":
        return GaussianTarget(design_cfg.theta_b_deg)
    if design_cfg.target == "profile":
        if not design_cfg.target_file:
            raise ConfigError("design.target_file", None, "a profile file when "
                              "design.target = 'profile'")
        return read_profile(design_cfg.target_file)
    raise ConfigError("design.target", design_cfg.target, "'gaussian' or 'profile'")
