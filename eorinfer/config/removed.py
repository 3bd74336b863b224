"""Configuration keys removed in 0.2.0: refused with the key that replaced them.

Release 0.1 read these old spellings with a warning and moved them to their new places; 0.2.0
reads only the new ones. A file or a ``--set`` that still uses an old key fails in one line
naming the old key and its replacement (:func:`refuse_removed`, :func:`refuse_removed_overrides`),
instead of the generic "unknown key" error. CHANGELOG.md, section 0.2.0, lists them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from eorinfer.config.core import parse_override
from eorinfer.errors import ConfigError

RENAMED: dict[tuple[str, ...], tuple[str, ...]] = {
    ("sbc", "walkers"): ("sbc", "sampler", "emcee", "walkers"),
    ("sbc", "ensembles"): ("sbc", "sampler", "emcee", "ensembles"),
    ("sbc", "steps"): ("sbc", "sampler", "emcee", "steps"),
    ("sbc", "check_every"): ("sbc", "sampler", "emcee", "check_every"),
    ("sbc", "burn"): ("sbc", "sampler", "emcee", "burn"),
    ("sbc", "nlive"): ("sbc", "sampler", "dynesty", "nlive"),
    ("sbc", "dlogz"): ("sbc", "sampler", "dynesty", "dlogz"),
    ("sbc", "dynesty_sample"): ("sbc", "sampler", "dynesty", "sample"),
    ("compare", "nlive"): ("compare", "sampler", "dynesty", "nlive"),
    ("compare", "dlogz"): ("compare", "sampler", "dynesty", "dlogz"),
    ("sampler", "referee_draws"): ("sampler", "referee", "draws"),
    ("beam", "design"): ("design", "file"),
}
"""Old key path -> the key path that replaced it (the value means the same)."""

ADVANCED: dict[str, tuple[str, ...]] = {
    "emcee": ("log_space", "independence_pilot", "independence_prior_share",
              "independence_refits", "independence_components"),
    "dynesty": ("mcse_replicates",),
    "referee": ("prior_share", "df", "widen", "widen_fit", "n_search", "n_stages", "n_starts",
                "components", "anneal_ess"),
}
"""Sampler settings moved under ``[sampler.<name>.advanced]`` in 0.2.0 (no analysis should
need them; the studies' ``[sbc.sampler]`` / ``[compare.sampler]`` overrides moved alike)."""



def _advanced_moves() -> dict[tuple[str, ...], tuple[str, ...]]:
    """Old path -> new path of every :data:`ADVANCED` key, in ``[sampler]`` and the studies."""
    out: dict[tuple[str, ...], tuple[str, ...]] = {}
    for table in (("sampler",), ("sbc", "sampler"), ("compare", "sampler")):
        for name, keys in ADVANCED.items():
            if name == "referee" and table != ("sampler",):
                continue  # the studies do not override the referee
            out.update({(*table, name, k): (*table, name, "advanced", k) for k in keys})
    return out


RENAMED.update(_advanced_moves())

REFEREE_BOOL = (("sampler", "referee"), ("sampler", "referee", "run"))
"""``sampler.referee = true`` (a bool once) -> ``sampler.referee.run = true``."""

REMOVED: dict[str, str] = {
    "seed": "no top-level 'seed' (removed in 0.2.0: it never seeded anything); set the seed "
            "of each step instead: noise.seed, sampler.seed, prune.seed, design.seed, "
            "array.seed, sbc.seed, tolerance.seed, compare.seeds",
}
"""Top-level keys that no longer exist -> what the error says instead."""


def _replacement(path: tuple[str, ...], value: Any) -> tuple[str, ...] | None:
    if path == REFEREE_BOOL[0] and isinstance(value, bool):
        return REFEREE_BOOL[1]
    return RENAMED.get(path)


def _refuse(path: tuple[str, ...], value: Any) -> None:
    if len(path) == 1 and path[0] in REMOVED:
        raise ConfigError(path[0], value, REMOVED[path[0]])
    new = _replacement(path, value)
    if new is not None:
        raise ConfigError(".".join(path), value, f"{'.'.join(new)} instead (the key was "
                          "renamed; the old spelling was removed in 0.2.0)")


def refuse_removed(raw: Mapping[str, Any]) -> None:
    """Fail on the first removed key of a raw configuration (a TOML file's tables).

    Parameters
    ----------
    raw : mapping
        Nested tables, as read from TOML.

    Raises
    ------
    ConfigError
        Naming the old key and the key that replaced it.
    """
    for key in REMOVED:
        if key in raw:
            _refuse((key,), raw[key])
    for old in [REFEREE_BOOL[0], *RENAMED]:
        table: Any = raw
        for key in old[:-1]:
            table = table.get(key) if isinstance(table, Mapping) else None
        if isinstance(table, Mapping) and old[-1] in table:
            _refuse(old, table[old[-1]])


def refuse_removed_overrides(overrides: Sequence[str]) -> None:
    """Fail on the first ``--set`` string that names a removed key.

    Parameters
    ----------
    overrides : sequence of str
        ``"section.key=value"`` strings.

    Raises
    ------
    ConfigError
        Naming the old key and the key that replaced it.
    """
    for text in overrides:
        path, value = parse_override(text)
        _refuse(tuple(path), value)
