"""Gaussian absorption trough (ARES ``gaussian_model``; SIGNAL_MODEL.md section 8.2).

delta T_b(nu) = A exp[-(nu - nu_0)^2 / (2 sigma^2)] + b  (mK).

The trough (turning point C) is exactly (nu_0, A + b); the model has no B and no D.
Evaluated by the compiled kernel of :mod:`eorinfer.signal.profiles` where built, else numpy.
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal import profiles
from eorinfer.signal.base import ParamSpec, SignalModel


def _add_one(freq: FloatArray, theta: FloatArray, out: FloatArray, scale: float) -> None:
    """numpy: out += scale * delta T_b for one theta (4,)."""
    a, nu0, sigma, b = theta.tolist()
    u = freq - nu0
    u *= np.sqrt(0.5) / sigma
    u *= u
    np.negative(u, out=u)
    np.exp(u, out=u)
    u *= a
    u += b
    u *= scale
    out += u


class GaussianModel(profiles.ProfileKernels, SignalModel):
    """Gaussian absorption trough.

    Parameters (``theta`` order): ``A`` (mK, <= 0, depth), ``nu0`` (MHz, > 0, centre),
    ``sigma`` (MHz, > 0, width), ``b`` (mK, constant offset). Defaults are ARES's:
    A = -100 mK, nu0 = 70 MHz, sigma = 10 MHz, b = 0.

    Parameters
    ----------
    kernel : {"c", "numpy"}, optional
        Evaluation kernel; None takes :data:`eorinfer.signal.profiles.KERNEL` ("c" when the
        compiled extension is built).

    References
    ----------
    Mirocha J., ARES documentation, ``gaussian_model``; Bernardi G. et al., 2016, MNRAS 461, 2847.
    """

    name = "gaussian"
    profile = "gaussian"
    add_one = staticmethod(_add_one)
    params = (
        ParamSpec("A", -100.0, "mK", upper=0.0, doc="trough amplitude (absorption, <= 0)"),
        ParamSpec("nu0", 70.0, "MHz", lower=0.0, open_lower=True, doc="trough centre"),
        ParamSpec("sigma", 10.0, "MHz", lower=0.0, open_lower=True, doc="Gaussian width"),
        ParamSpec("b", 0.0, "mK", doc="constant offset"),
    )

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        out = self._compiled_dtb(freq_mhz, theta)
        if out is not None:
            return out
        if theta.shape[0] == 1:  # 1-D path: fewer broadcast dimensions, faster
            a, nu0, sigma, b = theta[0].tolist()
            u = (freq_mhz - nu0) * (np.sqrt(0.5) / sigma)
            return (a * np.exp(-(u * u)) + b)[None, :]
        a, nu0, sigma, b = (theta[:, i : i + 1] for i in range(4))
        u = (freq_mhz[None, :] - nu0) / sigma
        return a * np.exp(-0.5 * u * u) + b

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """C = (nu0, A + b) exactly (None for A = 0, a flat spectrum); no B, no D."""
        a, nu0, _, b = (float(v) for v in np.asarray(theta, dtype=float))
        c = (nu0, a + b) if a < 0 else None
        return {"B": None, "C": c, "D": None}
