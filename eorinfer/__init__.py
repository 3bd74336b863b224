"""eorinfer: global 21 cm signal detection with a dense digital-beamforming array.

Importing the package only exposes names; it has no side effects. The public API is imported
on first access, so ``import eorinfer`` stays light:

- :class:`Problem` (:class:`eorinfer.pipeline.problem.Problem`): data, signal, foreground,
  noise and priors, and the likelihood they make; ``Problem.from_config(cfg, data=...,
  design=...)`` or ``Problem.from_objects(data, foreground, signal, priors=...)``;
- :func:`sample` (:func:`eorinfer.samplers.factory.sample`): ``sample(problem,
  sampler="dynesty", **settings) -> Result``, a built-in or plug-in sampler;
- :class:`SignalModel` and :class:`ParamSpec`: the contract of a plug-in signal model
  (docs/extending.md).
"""

from __future__ import annotations

import importlib
from typing import Any

from eorinfer._version import __version__

_LAZY = {"Problem": "eorinfer.pipeline.problem", "sample": "eorinfer.samplers.factory",
         "SignalModel": "eorinfer.signal.base", "ParamSpec": "eorinfer.signal.base"}

__all__ = ["ParamSpec", "Problem", "SignalModel", "__version__", "sample"]


def __getattr__(name: str) -> Any:
    """Import the public names on first access."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'eorinfer' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names (for tab completion)."""
    return sorted(__all__)
