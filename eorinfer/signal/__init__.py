"""Global 21 cm signal models: physical (after Mirocha / ARES), tanh, Gaussian, flattened Gaussian.

Use :func:`get_signal_model` (or :func:`signal_from_config` for a ``[signal]`` section); every
model shares the :class:`SignalModel` interface (``param_names``, ``defaults``, ``units``,
``bounds``, ``model(freq_mhz, theta)`` for one vector or a batch, ``evaluate`` for turning
points, tau_e and histories). Submodules are imported lazily, so ``import eorinfer.signal``
stays cheap.
"""

from eorinfer.signal.base import ParamSpec, SignalModel, SignalOutput, freq_to_z, z_to_freq
from eorinfer.signal.registry import (
    CONVENTIONS,
    SIGNAL_MODELS,
    get_signal_model,
    signal_from_config,
)

__all__ = [
    "CONVENTIONS",
    "SIGNAL_MODELS",
    "ParamSpec",
    "SignalModel",
    "SignalOutput",
    "freq_to_z",
    "get_signal_model",
    "signal_from_config",
    "z_to_freq",
]
