"""Mechanics of typed, validated configuration sections.

A section is a frozen dataclass whose fields carry their constraints in ``metadata``
(see :func:`setting`). :func:`build_section` turns a plain dictionary (from TOML) into a
section, and fails with a :class:`~eorinfer.errors.ConfigError` that names the dotted key,
the value and what is allowed for

- keys the section does not have (a typo is an error, never silently ignored),
- values of the wrong type,
- values outside their range or not among their choices.

Cross-field checks go in a ``check(self, prefix)`` method on the section.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, get_args, get_origin

from eorinfer.errors import ConfigError
from eorinfer.utils.overrides import parse_override

S = TypeVar("S")


def setting(default: Any = dataclasses.MISSING, *, doc: str = "", unit: str = "",
            gt: float | None = None, ge: float | None = None, lt: float | None = None,
            le: float | None = None, default_factory: Any = dataclasses.MISSING,
            merge: bool = False) -> Any:
    """Declare a configuration field with its documentation, unit and range.

    Parameters
    ----------
    default : object, optional
        Default value.
    doc : str
        One-line description (shown in error messages and ``eorinfer config --show``).
    unit : str
        Physical unit, e.g. ``"MHz"``.
    gt, ge, lt, le : float, optional
        Exclusive / inclusive bounds for numbers (applied elementwise to sequences).
    default_factory : callable, optional
        Factory for mutable defaults.
    merge : bool
        A table field whose given value is merged key by key (recursively) onto the default
        table instead of replacing it (see :func:`deep_merge`).

    Returns
    -------
    dataclasses.Field
    """
    meta = {"doc": doc, "unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "merge": merge}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _describe(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_describe(a) for a in get_args(tp))
    if tp is type(None):
        return "nothing (leave the key out)"
    if origin in (tuple, list):
        return f"a list of {_describe(get_args(tp)[0])}"
    if origin in (dict, Mapping):
        return f"a table of {_describe(get_args(tp)[1])}"
    if dataclasses.is_dataclass(tp):
        return f"a table [{tp.__name__}]"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _convert(value: Any, tp: Any, key: str) -> Any:
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin is Literal:
        if value in get_args(tp) and type(value) is type(next(iter(get_args(tp)))):
            return value
        raise ConfigError(key, value, _describe(tp))
    if origin in (types.UnionType, typing.Union):
        if value is None and type(None) in get_args(tp):
            return None
        errors = []
        for arg in get_args(tp):
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key)
            except ConfigError as exc:
                errors.append(exc)
        raise ConfigError(key, value, _describe(tp))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(key, value, "a number")
        if not math.isfinite(value):
            raise ConfigError(key, value, "a finite number (not inf or nan)")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, value, "an integer")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, value, "true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(key, value, "a string")
        return value
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            raise ConfigError(key, value, _describe(tp))
        (item_tp, *rest) = get_args(tp)
        return tuple(_convert(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value))
    if origin in (dict, Mapping):
        if not isinstance(value, Mapping):
            raise ConfigError(key, value, _describe(tp))
        _, val_tp = get_args(tp)
        return {str(k): _convert(v, val_tp, f"{key}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(key, value, _describe(tp))
        return build_section(tp, value, key)
    raise TypeError(f"unsupported configuration type {tp!r} for {key}")


def _check_range(value: Any, meta: Mapping[str, Any], key: str) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, int | float) or isinstance(v, bool):
            continue
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        if meta.get("gt") is not None and not v > meta["gt"]:
            raise ConfigError(key, value, f"a value > {meta['gt']}{unit}")
        if meta.get("ge") is not None and not v >= meta["ge"]:
            raise ConfigError(key, value, f"a value >= {meta['ge']}{unit}")
        if meta.get("lt") is not None and not v < meta["lt"]:
            raise ConfigError(key, value, f"a value < {meta['lt']}{unit}")
        if meta.get("le") is not None and not v <= meta["le"]:
            raise ConfigError(key, value, f"a value <= {meta['le']}{unit}")


def require_power_of_two(value: int, key: str) -> None:
    """HEALPix resolutions: ``nside`` must be a power of 2 (1, 2, 4, ..., 8192).

    Raises
    ------
    ConfigError
        Naming the nearest allowed values.
    """
    if value >= 1 and value & (value - 1) == 0 and value <= 8192:
        return
    lower = 1 << max(int(value).bit_length() - 1, 0) if value >= 1 else 1
    near = f" (nearest: {lower} or {lower * 2})" if 1 <= value <= 8192 else ""
    raise ConfigError(key, value, f"a power of 2 between 1 and 8192 (HEALPix nside){near}")


def build_section(cls: type[S], data: Mapping[str, Any], prefix: str = "") -> S:
    """Build and validate a section dataclass from a plain mapping.

    Parameters
    ----------
    cls : dataclass type
        The section.
    data : mapping
        Raw values (from TOML or overrides); missing keys take their defaults.
    prefix : str
        Dotted path of the section, used in error messages.

    Returns
    -------
    instance of ``cls``

    Raises
    ------
    ConfigError
        On an unknown key, a wrong type, or a value out of range.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    dot = f"{prefix}." if prefix else ""
    unknown = [k for k in data if k not in fields]
    if unknown:
        key = unknown[0]
        close = difflib.get_close_matches(key, list(fields), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"{dot}{key}", data[key],
                          f"a known key of [{prefix or 'top level'}]: "
                          f"{', '.join(sorted(fields))}{hint}")
    kwargs = {}
    for name, value in data.items():
        f = fields[name]
        if f.metadata.get("merge") and isinstance(value, Mapping):
            value = deep_merge(f.default_factory(), value)
        converted = _convert(value, hints[name], f"{dot}{name}")
        _check_range(converted, f.metadata, f"{dot}{name}")
        kwargs[name] = converted
    for name, f in fields.items():
        if name in kwargs:
            continue
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{dot}{name}", None, f"a value ({_describe(hints[name])}); "
                              "this key is required")
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if callable(check):
        check(prefix)
    return obj


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged onto it, table by table (``over`` wins; new dicts).

    Parameters
    ----------
    base, over : mapping
        Nested tables (plain dicts, as read from TOML).

    Returns
    -------
    dict
    """
    out = {k: (deep_merge(v, {}) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = deep_merge(v, {}) if isinstance(v, Mapping) else v
    return out


def to_dict(section: Any) -> Any:
    """Turn a section (recursively) into plain TOML-serialisable values; ``None`` is dropped."""
    if dataclasses.is_dataclass(section) and not isinstance(section, type):
        out = {}
        for f in dataclasses.fields(section):
            value = to_dict(getattr(section, f.name))
            if value is not None:
                out[f.name] = value
        return out
    if isinstance(section, Mapping):
        return {str(k): to_dict(v) for k, v in section.items() if v is not None}
    if isinstance(section, tuple | list):
        return [to_dict(v) for v in section]
    return section


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``--set`` overrides to a raw configuration dictionary (returns a new dict).

    Parameters
    ----------
    data : dict
        Raw nested configuration.
    overrides : sequence of str
        ``"section.key=value"`` strings.

    Returns
    -------
    dict
    """
    import copy

    out = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        node = out
        for part in path[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(".".join(path), value,
                                  f"a key inside a table, but {part!r} is not a table")
            node = child
        node[path[-1]] = value
    return out
