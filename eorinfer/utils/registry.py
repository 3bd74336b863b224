"""Plug-ins by name: one :class:`Registry` per family of models, and the four families.

A family (signal models, foreground families, beams, sampler adapters) maps names to classes.
A name is looked up, in this order, as

1. a name registered with :meth:`Registry.register` (the built-ins register themselves this
   way, in the module named by the registry's ``home``, imported on first use);
2. an import path ``"package.module:Name"`` (the module must be importable, e.g. on
   ``sys.path`` or ``PYTHONPATH``);
3. an entry point of an installed distribution in the family's group (``eorinfer.signal_models``,
   ``eorinfer.foregrounds``, ``eorinfer.beams``, ``eorinfer.samplers``), read with
   :mod:`importlib.metadata` only when the name is neither of the above.

A name that is unknown, a path that does not import, or a class that breaks the family's
contract (checked by the ``contract`` function the home module installs, on a probe call) is a
:class:`~eorinfer.errors.ConfigError` naming the key (e.g. ``signal.model``), the name or path,
and what is missing. The built-ins are trusted: their contract is not probed.

>>> from eorinfer.utils.registry import signals
>>> "tanh" in signals.names()
True
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable
from typing import Any

from eorinfer.errors import ConfigError

Contract = Callable[[Any, str, str], None]
"""``contract(obj, key, name)``: raise :class:`ConfigError` if ``obj`` breaks the contract."""


class Registry:
    """Names of one family of plug-ins and the classes they stand for.

    Parameters
    ----------
    family : str
        What the family is, for messages (e.g. ``"signal model"``).
    key : str
        The configuration key that names a member (e.g. ``"signal.model"``).
    group : str
        The entry-point group installed distributions register members in.
    home : str
        The module that registers the built-ins (and installs the contract); imported the
        first time a member is loaded.
    builtins : tuple of str
        The names shipped with eorinfer (the home module registers each of them); known
        here without importing anything, so that a configuration naming one is validated
        for free (:meth:`validate`).
    """

    def __init__(self, family: str, key: str, group: str, home: str,
                 builtins: tuple[str, ...] = ()) -> None:
        self.family = family
        self.key = key
        self.group = group
        self.home = home
        self.builtins = tuple(builtins)
        self._entries: dict[str, Any] = {}
        self._builtin: set[str] = set()
        self._contract: Contract | None = None
        self._loaded: dict[str, Any] = {}

    # -- registration ---------------------------------------------------------------------
    def register(self, name: str, target: Any = None, *, builtin: bool = False) -> Any:
        """Register ``target`` (a class, or a lazy ``"package.module:Name"`` path) as ``name``.

        Without ``target`` this is a class decorator: ``@signals.register("my_model")``.

        Parameters
        ----------
        name : str
            The name used in configuration files (no ``:``).
        target : class or str, optional
            The member, or its import path (imported when first used).
        builtin : bool
            Mark a member shipped with eorinfer (its contract is trusted, not probed).

        Returns
        -------
        The decorator (without ``target``) or ``target``.
        """
        if ":" in name or not name:
            raise ValueError(f"a registered {self.family} name must be non-empty and have no "
                             f"':' (got {name!r})")
        if target is None:
            return lambda cls: self.register(name, cls, builtin=builtin)
        self._entries[name] = target
        self._loaded.pop(name, None)
        if builtin:
            self._builtin.add(name)
        return target

    def set_contract(self, contract: Contract) -> None:
        """Install the check every plug-in member passes (called by the home module)."""
        self._contract = contract

    # -- lookup ---------------------------------------------------------------------------
    def _ensure_home(self) -> None:
        importlib.import_module(self.home)

    def builtin_names(self) -> tuple[str, ...]:
        """The names shipped with eorinfer (nothing is imported)."""
        return self.builtins

    def plugin_names(self) -> tuple[str, ...]:
        """Names registered in this session and installed entry points (not built-in)."""
        out = [n for n in self._entries if n not in self._builtin and n not in self.builtins]
        out += [n for n in sorted(_entry_points(self.group)) if n not in out]
        return tuple(n for n in out if n not in self.builtins)

    def names(self) -> tuple[str, ...]:
        """Every name: built-in, registered in this session, then installed entry points."""
        return self.builtins + self.plugin_names()

    def is_builtin(self, name: str) -> bool:
        """True for a name shipped with eorinfer (nothing is imported)."""
        return name in self.builtins

    def plugins(self) -> dict[str, str]:
        """Plug-in names and where they come from (``"entry point pkg.mod:Name"`` etc.).

        Nothing of a distribution is imported: an entry point is described by its value. The
        home module is (it registers the names it ships as plug-ins, e.g. optional extras).
        """
        self._ensure_home()
        eps = _entry_points(self.group)
        out = {}
        for name in self.plugin_names():
            if name in self._entries:
                target = self._entries[name]
                where = target if isinstance(target, str) else \
                    f"{getattr(target, '__module__', '?')}:{getattr(target, '__qualname__', '?')}"
                out[name] = f"registered {where}"
            else:
                out[name] = f"entry point {eps[name].value} ({self.group})"
        return out

    def validate(self, name: Any, key: str | None = None, also: tuple[str, ...] = ()) -> None:
        """Check a configured name: free for a built-in, a full :meth:`load` otherwise.

        Parameters
        ----------
        name : str
            The configured value.
        key : str, optional
            The configuration key in error messages (default ``self.key``).
        also : tuple of str
            Further names the key accepts that are not members (e.g. ``"both"`` samplers).

        Raises
        ------
        ConfigError
            For an unknown name (with the closest known one), a path that does not import,
            or a member that breaks the family's contract.
        """
        if isinstance(name, str) and name in self.builtins + tuple(also):
            return
        self._ensure_home()  # names the home module registers (e.g. optional extras)
        if (isinstance(name, str) and name and ":" not in name and name not in self._entries
                and name not in _entry_points(self.group)):
            raise ConfigError(self.key if key is None else key, name,
                              self._unknown(name, tuple(also)))
        self.load(name, key)

    def load(self, name: str, key: str | None = None) -> Any:
        """The member called ``name``, its contract checked (plug-ins only).

        Parameters
        ----------
        name : str
            A registered name, a ``"package.module:Name"`` path or an entry-point name.
        key : str, optional
            The configuration key in error messages (default ``self.key``).

        Returns
        -------
        The class (or factory) registered under ``name``.

        Raises
        ------
        ConfigError
            For an unknown name, a path that does not import, or a broken contract.
        """
        key = self.key if key is None else key
        if not isinstance(name, str) or not name:
            raise ConfigError(key, name, f"the name of a {self.family}: {self._listing()}")
        if name in self._loaded:
            return self._loaded[name]
        self._ensure_home()
        if name in self._entries:
            obj = self._entries[name]
            if isinstance(obj, str):
                obj = import_path(obj, key)
        elif ":" in name:
            obj = import_path(name, key)
        else:
            eps = _entry_points(self.group)
            if name not in eps:
                raise ConfigError(key, name, self._unknown(name))
            obj = _load_entry_point(eps[name], key, name)
        if name not in self._builtin and self._contract is not None:
            self._contract(obj, key, name)
        self._loaded[name] = obj
        return obj

    def _listing(self) -> str:
        return ", ".join(self.names()) + " or 'package.module:Name'"

    def _unknown(self, name: str, also: tuple[str, ...] = ()) -> str:
        names = self.names() + also
        close = difflib.get_close_matches(name, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return f"a {self.family}: one of {', '.join(names)}, or 'package.module:Name'{hint}"


def import_path(path: str, key: str) -> Any:
    """The object an import path ``"package.module:Name"`` (or ``...:Outer.Inner``) names.

    Parameters
    ----------
    path : str
    key : str
        The configuration key in error messages.

    Raises
    ------
    ConfigError
        If the path is malformed, the module does not import, or it has no such name.
    """
    module, sep, attr = path.partition(":")
    if not sep or not module or not attr:
        raise ConfigError(key, path, "an import path 'package.module:Name'")
    try:
        obj: Any = importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - any failure of the user's module is reported
        raise ConfigError(key, path, f"an importable module: importing {module!r} failed "
                          f"({type(exc).__name__}: {exc})") from exc
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ConfigError(key, path, f"a module {module!r} that defines {attr!r} "
                              f"(it has no {part!r})")
        obj = getattr(obj, part)
    return obj


def _entry_points(group: str) -> dict[str, Any]:
    """Installed entry points of ``group`` by name.

    Read on each call (cheap), so that distributions added to ``sys.path`` are seen.
    """
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=group)}


def _load_entry_point(ep: Any, key: str, name: str) -> Any:
    try:
        return ep.load()
    except Exception as exc:  # noqa: BLE001 - the distribution's failure is reported
        raise ConfigError(key, name, f"an entry point of {ep.group!r} that loads: {ep.value!r} "
                          f"failed ({type(exc).__name__}: {exc})") from exc


def require_method(obj: Any, method: str, key: str, name: str, what: str) -> None:
    """Raise :class:`ConfigError` unless class ``obj`` defines a callable ``method``."""
    if not callable(getattr(obj, method, None)):
        raise ConfigError(key, name, f"{what} with a method {method}() (missing)")


signals = Registry("signal model", "signal.model", "eorinfer.signal_models",
                   "eorinfer.signal.registry",
                   ("physical", "tanh", "gaussian", "flattened_gaussian", "none"))
"""Signal models: subclasses of :class:`eorinfer.signal.SignalModel`."""

foregrounds = Registry("foreground family", "foreground.model", "eorinfer.foregrounds",
                       "eorinfer.foreground.factory",
                       ("logpoly", "linlog", "edges_poly", "edges_physical", "maxsmooth",
                        "regions"))
"""Foreground families: subclasses of :class:`eorinfer.foreground.Foreground`."""

beams = Registry("beam", "beam.kind", "eorinfer.beams", "eorinfer.beam.factory",
                 ("gaussian", "dipole", "halfwave_dipole", "isotropic", "lpda", "file",
                  "embedded", "station"))
"""Beams: subclasses of :class:`eorinfer.beam.base.Beam`."""

samplers = Registry("sampler", "sampler.name", "eorinfer.samplers", "eorinfer.samplers.factory",
                    ("emcee", "dynesty"))
"""Sampler adapters: subclasses of :class:`eorinfer.samplers.Sampler`."""

FAMILIES: dict[str, Registry] = {r.key: r for r in (signals, foregrounds, beams, samplers)}
"""The registries by configuration key."""

GROUPS: dict[str, str] = {r.group: r.family for r in (signals, foregrounds, beams, samplers)}
"""The entry-point groups installed distributions register plug-ins in, and their family."""
