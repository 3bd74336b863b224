"""Tiny 21 cm models for the inference tests (independent of eorinfer.signal)."""

import numpy as np


class Trough:
    """Gaussian absorption trough in mK: A exp(-(nu - nu0)^2 / (2 w^2))."""

    param_names = ("A", "nu0", "w")

    def __call__(self, freq, theta):
        th = np.atleast_2d(theta)
        out = th[:, :1] * np.exp(-0.5 * ((freq[None, :] - th[:, 1:2]) / th[:, 2:3]) ** 2)
        return out[0] if np.ndim(theta) == 1 else out


class Amplitude:
    """A fixed-shape trough with a free amplitude (mK): linear in A."""

    param_names = ("A",)

    def __call__(self, freq, theta):
        th = np.atleast_2d(theta)
        out = th[:, :1] * np.exp(-0.5 * ((freq[None, :] - 75.0) / 8.0) ** 2)
        return out[0] if np.ndim(theta) == 1 else out
