"""The zero signal: no 21 cm parameters (foreground-only fits, null tests)."""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal.base import SignalModel


class NullModel(SignalModel):
    """delta T_b = 0 mK at every frequency; ``theta`` has shape (0,) or (n_batch, 0)."""

    name = "none"
    params = ()

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        return np.zeros((theta.shape[0], freq_mhz.size))

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """No turning points."""
        return {"B": None, "C": None, "D": None}
