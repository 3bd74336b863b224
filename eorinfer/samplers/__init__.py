"""Sampler adapters (emcee, dynesty) behind one interface, and pools.

``samplers.emcee`` and ``samplers.dynesty`` are the only modules importing those packages; they
are imported on use, not here. :func:`get_sampler` also finds plug-in adapters (see
:mod:`eorinfer.utils.registry`). The names below are imported on first access, so that the
factory (and a configuration naming a sampler) does not load the inference stack.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {"Posterior": "eorinfer.samplers.base", "Sampler": "eorinfer.samplers.base",
         "from_config": "eorinfer.samplers.factory", "get_sampler": "eorinfer.samplers.factory",
         "sampler_settings": "eorinfer.samplers.factory", "MPIPool": "eorinfer.samplers.pool",
         "is_master": "eorinfer.samplers.pool", "make_pool": "eorinfer.samplers.pool",
         "sample": "eorinfer.samplers.factory"}

__all__ = ["MPIPool", "Posterior", "Sampler", "from_config", "get_sampler", "is_master",
           "make_pool", "sample", "sampler_settings"]


def __getattr__(name: str) -> Any:
    """Import the public names on first access."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'eorinfer.samplers' has no attribute {name!r}")
