"""Flattened Gaussian absorption profile of Bowman et al. (2018), the EDGES profile.

delta T_b(nu) = -A (1 - exp(-tau e^B)) / (1 - exp(-tau)),
B = 4 (nu - nu_0)^2 / w^2 * ln[-(1/tau) ln((1 + e^-tau) / 2)]  (mK).

Properties used by the tests: the trough is exactly (nu_0, -A); the full width at half
depth is exactly w for every tau; tau -> 0 gives a Gaussian of FWHM w; larger tau flattens
the bottom. Evaluated by the compiled kernel of :mod:`eorinfer.signal.profiles` where built,
else numpy.
"""

from __future__ import annotations

import math

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal import profiles
from eorinfer.signal.base import ParamSpec, SignalModel


def _flat_log(tau: FloatArray) -> FloatArray:
    """ln[-(1/tau) ln((1 + e^-tau)/2)], accurate for small tau (-> -ln 2 as tau -> 0)."""
    inner = -np.log1p(0.5 * np.expm1(-tau)) / tau
    return np.log(inner)


def _add_one(freq: FloatArray, theta: FloatArray, out: FloatArray, scale: float) -> None:
    """numpy: out += scale * delta T_b for one theta (4,)."""
    a, nu0, w, tau = theta.tolist()
    c = 4.0 * math.log(-math.log1p(0.5 * math.expm1(-tau)) / tau) / (w * w)
    b = freq - nu0
    b *= b
    b *= c
    np.exp(b, out=b)
    b *= -tau
    np.expm1(b, out=b)
    b *= scale * a / -math.expm1(-tau)
    out += b


class FlattenedGaussianModel(profiles.ProfileKernels, SignalModel):
    """EDGES flattened Gaussian.

    Parameters (``theta`` order): ``A`` (mK, >= 0, depth of the trough), ``nu0`` (MHz, > 0),
    ``w`` (MHz, > 0, full width at half depth), ``tau_flat`` (> 0, flattening). Defaults
    are the EDGES best fit: A = 500 mK, nu0 = 78 MHz, w = 19 MHz, tau = 7.

    Parameters
    ----------
    kernel : {"c", "numpy"}, optional
        Evaluation kernel; None takes :data:`eorinfer.signal.profiles.KERNEL` ("c" when the
        compiled extension is built).

    References
    ----------
    Bowman J. D., Rogers A. E. E., Monsalve R. A., Mozdzen T. J., Mahesh N., 2018,
    Nature 555, 67 (eq. 2 of Methods).
    """

    name = "flattened_gaussian"
    profile = "flattened"
    add_one = staticmethod(_add_one)
    params = (
        ParamSpec("A", 500.0, "mK", lower=0.0, doc="trough depth (delta T_b(nu0) = -A)"),
        ParamSpec("nu0", 78.0, "MHz", lower=0.0, open_lower=True, doc="trough centre"),
        ParamSpec("w", 19.0, "MHz", lower=0.0, open_lower=True, doc="full width at half depth"),
        ParamSpec("tau_flat", 7.0, "", lower=0.0, open_lower=True, doc="flattening factor"),
    )

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        out = self._compiled_dtb(freq_mhz, theta)
        if out is not None:
            return out
        if theta.shape[0] == 1:  # one vector: the scalar factors in Python floats
            a, nu0, w, tau = theta[0].tolist()
            flat = math.log(-math.log1p(0.5 * math.expm1(-tau)) / tau)
            d = freq_mhz - nu0
            big_b = (4.0 * flat / (w * w)) * (d * d)
            return ((a / -math.expm1(-tau)) * np.expm1(-tau * np.exp(big_b)))[None, :]
        a, nu0, w, tau = (theta[:, i : i + 1] for i in range(4))
        big_b = 4.0 * ((freq_mhz[None, :] - nu0) / w) ** 2 * _flat_log(tau)
        return a * np.expm1(-tau * np.exp(big_b)) / -np.expm1(-tau)

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """C = (nu0, -A) exactly (None for A = 0); no B, no D."""
        a, nu0 = (float(v) for v in np.asarray(theta, dtype=float)[:2])
        return {"B": None, "C": (nu0, -a) if a > 0 else None, "D": None}

