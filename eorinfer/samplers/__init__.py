"""Sampler adapters (emcee, dynesty) behind one interface, and pools.

``samplers.emcee`` and ``samplers.dynesty`` are the only modules importing those packages; they
are imported on use, not here.
"""

from eorinfer.samplers.base import Posterior, Sampler
from eorinfer.samplers.factory import from_config, sampler_settings
from eorinfer.samplers.pool import MPIPool, is_master, make_pool


def get_sampler(name: str) -> type[Sampler]:
    """The adapter class called ``name`` (``"emcee"`` or ``"dynesty"``)."""
    if name == "emcee":
        from eorinfer.samplers.emcee import EmceeSampler

        return EmceeSampler
    if name == "dynesty":
        from eorinfer.samplers.dynesty import DynestySampler

        return DynestySampler
    from eorinfer.errors import ConfigError

    raise ConfigError("sampler.name", name, "'emcee' or 'dynesty'")


__all__ = ["MPIPool", "Posterior", "Sampler", "from_config", "get_sampler", "is_master",
           "make_pool", "sampler_settings"]
