"""Old spellings of configuration keys, mapped onto the new ones for one release.

Sampler settings used to be spelled in three sections; they now live in ``[sampler]``, and a
study overrides the same keys in its own ``[<study>.sampler]`` table. :func:`migrate` rewrites
a raw configuration (a TOML file's tables) and :func:`migrate_overrides` the ``--set``
strings, each with one :class:`FutureWarning` line naming every old key it mapped. Giving a
key in both spellings, with different values, is an error.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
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
    # beam.design (the station weights) and design.file (reuse a design) both named a design.nc
    ("beam", "design"): ("design", "file"),
}
"""Old key path -> new key path (the value is unchanged)."""

REMOVED: dict[str, str] = {
    "seed": "the top-level 'seed' is not used (it never seeded anything) and will be rejected "
            "in the next release: set the seed of each step instead (noise.seed, sampler.seed, "
            "prune.seed, design.seed, array.seed, sbc.seed, tolerance.seed, compare.seeds)",
}
"""Top-level keys that no longer mean anything: ignored for one release, with this warning."""

_REFEREE = ("sampler", "referee")  # a bool once, now the table [sampler.referee]
_REFEREE_RUN = ("sampler", "referee", "run")


def _new_path(path: tuple[str, ...], value: Any) -> tuple[str, ...] | None:
    if path == _REFEREE and isinstance(value, bool):
        return _REFEREE_RUN
    return RENAMED.get(path)


def _warn(moved: Sequence[tuple[tuple[str, ...], tuple[str, ...]]]) -> None:
    if moved:
        pairs = ", ".join(f"{'.'.join(old)} -> {'.'.join(new)}" for old, new in moved)
        warnings.warn(f"deprecated configuration keys, removed in the next release: {pairs}",
                      FutureWarning, stacklevel=3)


def migrate(raw: dict[str, Any]) -> dict[str, Any]:
    """A raw configuration with every old key moved to its new place (a new dict).

    Parameters
    ----------
    raw : dict
        Nested tables, as read from TOML.

    Returns
    -------
    dict

    Raises
    ------
    ConfigError
        When a key is given in both its old and its new spelling, with different values.
    """
    out = copy.deepcopy(raw)
    moved = []
    for old in [_REFEREE, *RENAMED]:  # the bool first: referee_draws goes into its table
        table = out.get(old[0])
        if not isinstance(table, dict) or old[1] not in table:
            continue
        value = table[old[1]]
        new = _new_path(old, value)
        if new is None:
            continue
        del table[old[1]]
        node = out
        for part in new[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(".".join(new[:new.index(part) + 1]), child, "a table")
            node = child
        if new[-1] in node and node[new[-1]] != value:
            raise ConfigError(".".join(old), value, f"only one of {'.'.join(old)} (deprecated) "
                              f"and {'.'.join(new)}")
        node[new[-1]] = value
        moved.append((old, new))
    _warn(moved)
    return out


def migrate_overrides(overrides: Sequence[str]) -> list[str]:
    """``--set`` strings with every old key path replaced by its new one.

    Parameters
    ----------
    overrides : sequence of str
        ``"section.key=value"`` strings.

    Returns
    -------
    list of str
    """
    out, moved = [], []
    direct = {}
    for text in overrides:
        path, value = parse_override(text)
        new = _new_path(tuple(path), value)
        if new is None:
            direct[tuple(path)] = value
            out.append(text)
            continue
        out.append(".".join(new) + "=" + text.split("=", 1)[1])
        moved.append((tuple(path), new, value))
    for old, new, value in moved:
        if new in direct and direct[new] != value:
            raise ConfigError(".".join(old), value, f"only one of {'.'.join(old)} (deprecated) "
                              f"and {'.'.join(new)}")
    _warn([(old, new) for old, new, _ in moved])
    return out


def drop_removed(raw: dict[str, Any]) -> dict[str, Any]:
    """A raw configuration without the keys of :data:`REMOVED`, each with its warning line.

    Called after the ``--set`` overrides are applied, so a removed key given either way is
    dropped.
    """
    gone = [key for key in REMOVED if key in raw]
    for key in gone:
        warnings.warn(REMOVED[key], FutureWarning, stacklevel=3)
    return {k: v for k, v in raw.items() if k not in gone} if gone else raw
