"""Reading a measured sky spectrum from a text table (CSV, TSV or whitespace separated).

Layouts
-------
- A header line (optionally after ``#``) naming the columns, or no header at all.
- Separator: a comma when the first table line has one, else a tab, else runs of blanks.
  With blanks, a unit in brackets belongs to the name before it (``freq [MHz]``).
- Lines that are blank or start with ``#`` are comments (except a ``#`` header, see below).

Columns
-------
Each role is found, in this order of precedence, by

1. ``columns`` (the ``[data] columns`` table): role -> column name (case-insensitive) or
   0-based position;
2. the header names, case-insensitive, with these aliases (a prefix such as ``a:`` is
   ignored, so the EDGES ``a: Tsky [K]`` is ``tsky``):

   ========  =========================================================
   role      names
   ========  =========================================================
   freq      freq, frequency, nu, f, freq_mhz, frequency_mhz, nu_mhz
   t         t, tsky, temp, temperature, t_k, tsky_k, tant, t_ant
   sigma     sigma, err, error, sigma_k, err_k, error_k, noise, sd
   weight    weight, weights, flag, w
   ========  =========================================================

3. position, when the file has no header: freq, T[, sigma[, weight]].

Other columns are ignored. ``freq`` and ``t`` are required.

Units
-----
From the header, in brackets or parentheses after the name (``[MHz]``, ``(GHz)``) or as a
``_mhz`` / ``_k`` suffix: frequency in Hz, kHz, MHz (default) or GHz; temperature and sigma in
K (default) or mK. Conversions shift the decimal point of the number as written (decimal
arithmetic, one rounding to float), so ``0.0752 GHz`` reads as exactly the float ``75.2``.

Weights
-------
A weight of 0 flags the channel: it is dropped (its T may be 0 or NaN), and never enters the
likelihood. Positive weights scale the inverse variance: sigma_eff = sigma / sqrt(weight).
A column named ``flag`` is read the same way (1 = good, 0 = flagged), as in published
global-signal releases. Negative weights are an error.

Every error names the file, the line (1-based) and the column.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from eorinfer._typing import BoolArray, FloatArray
from eorinfer.errors import InputError

ROLES = ("freq", "t", "sigma", "weight")
ALIASES: dict[str, tuple[str, ...]] = {
    "freq": ("freq", "frequency", "nu", "f", "freq_mhz", "frequency_mhz", "nu_mhz"),
    "t": ("t", "tsky", "temp", "temperature", "t_k", "tsky_k", "tant", "t_ant"),
    "sigma": ("sigma", "err", "error", "sigma_k", "err_k", "error_k", "noise", "sd"),
    "weight": ("weight", "weights", "flag", "w"),
}
#: decimal exponent that converts a value in the unit to the package unit (MHz or K).
FREQ_UNITS = {"hz": -6, "khz": -3, "mhz": 0, "ghz": 3}
TEMP_UNITS = {"k": 0, "mk": -3}
_UNIT_RE = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$")
_WS_HEADER_RE = re.compile(r"[^\s\[(]+(?:\s*[\[(][^\])]*[\])])?")


@dataclass(frozen=True)
class TextSpectrum:
    """A spectrum table as read, flagged channels included.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_rows,)
        Channel centres in MHz.
    t_k : ndarray, shape (n_rows,)
        Temperatures in K (NaN allowed only where flagged).
    sigma_k : ndarray, shape (n_rows,) or None
        Noise sd in K from the file (before weighting), None without a sigma column.
    weights : ndarray, shape (n_rows,)
        Weights (1 without a weight column); 0 = flagged.
    lines : ndarray of int, shape (n_rows,)
        1-based line number of each row in the file.
    columns : dict
        role -> header name (or ``"column <i>"``) of the column used.
    units : dict
        role -> unit read (``"MHz"``, ``"mK"`` ...).
    """

    freq_mhz: FloatArray
    t_k: FloatArray
    sigma_k: FloatArray | None
    weights: FloatArray
    lines: np.ndarray
    columns: dict[str, str]
    units: dict[str, str]

    @property
    def flagged(self) -> BoolArray:
        """True where the weight is 0."""
        return self.weights == 0


def _split(line: str, sep: str | None) -> list[str]:
    if sep is None:
        return line.split()
    return [c.strip() for c in line.split(sep)]


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def parse_name(raw: str) -> tuple[str, str | None]:
    """Header cell -> (normalised name, unit or None).

    ``"a: Tsky [K]"`` -> ``("tsky", "k")``; ``"freq_mhz"`` -> ``("freq_mhz", "mhz")``.
    """
    text = raw.strip().strip('"').strip("'")
    unit = None
    m = _UNIT_RE.match(text)
    if m:
        text, unit = m.group(1), m.group(2).strip().lower()
    if ":" in text:
        text = text.split(":", 1)[1]
    name = re.sub(r"[\s\-]+", "_", text.strip().lower())
    if unit is None:
        for suffix in ("_ghz", "_mhz", "_khz", "_hz", "_mk", "_k"):
            if name.endswith(suffix) and len(name) > len(suffix):
                unit = suffix[1:]
                break
    return name, unit


def _header_cells(line: str, sep: str | None) -> list[str]:
    if sep is None:
        return _WS_HEADER_RE.findall(line)
    return _split(line, sep)


def _find_roles(names: list[str], columns: Mapping[str, str | int], where: str
                ) -> dict[str, int]:
    """Column index of each role present."""
    found: dict[str, int] = {}
    for role, spec in columns.items():
        if role not in ROLES:
            raise InputError(f"{where}: data.columns has an unknown role {role!r}; the roles "
                             f"are {', '.join(ROLES)}")
        if isinstance(spec, bool) or not isinstance(spec, int | str):
            raise InputError(f"{where}: data.columns.{role} = {spec!r}: expected a column "
                             "name or a 0-based position")
        if isinstance(spec, int):
            if not 0 <= spec < len(names):
                raise InputError(f"{where}: data.columns.{role} = {spec} but the table has "
                                 f"{len(names)} columns (positions 0..{len(names) - 1})")
            found[role] = spec
        else:
            want = parse_name(spec)[0]
            hits = [i for i, n in enumerate(names) if n == want]
            if not hits:
                raise InputError(f"{where}: data.columns.{role} = {spec!r} is not a column of "
                                 f"the header ({', '.join(names)})")
            found[role] = hits[0]
    for role in ROLES:
        if role in found:
            continue
        hits = [i for i, n in enumerate(names) if n in ALIASES[role]
                and i not in found.values()]
        if len(hits) > 1:
            raise InputError(f"{where}: columns {', '.join(names[i] for i in hits)} all look "
                             f"like the {role} column; name one with data.columns.{role}")
        if hits:
            found[role] = hits[0]
    return found


def _unit_exponent(role: str, unit: str | None, where: str, col: str) -> tuple[int, str]:
    table = FREQ_UNITS if role == "freq" else TEMP_UNITS if role in ("t", "sigma") else None
    if table is None or unit is None or unit == "":
        default = {"freq": "MHz", "t": "K", "sigma": "K"}.get(role, "")
        return 0, default
    key = unit.lower()
    if key not in table:
        allowed = ", ".join(["Hz", "kHz", "MHz", "GHz"] if role == "freq" else ["K", "mK"])
        raise InputError(f"{where}, column {col!r}: unknown unit [{unit}]; expected one of "
                         f"{allowed}")
    pretty = {"hz": "Hz", "khz": "kHz", "mhz": "MHz", "ghz": "GHz", "k": "K", "mk": "mK"}
    return table[key], pretty[key]


def _value(token: str, exponent: int, where: str) -> float:
    if exponent == 0:
        try:
            return float(token)
        except ValueError:
            raise InputError(f"{where}: {token!r} is not a number") from None
    try:
        d = Decimal(token)
    except InvalidOperation:
        raise InputError(f"{where}: {token!r} is not a number") from None
    return float(d.scaleb(exponent)) if d.is_finite() else float(d)


def read_text_spectrum(path: str | os.PathLike[str],
                       columns: Mapping[str, str | int] | None = None) -> TextSpectrum:
    """Read a spectrum table (see the module docstring for layouts, columns and units).

    Parameters
    ----------
    path : path
        The text file.
    columns : mapping, optional
        role (freq, t, sigma, weight) -> column name or 0-based position.

    Returns
    -------
    TextSpectrum
        Every row, flagged ones included.

    Raises
    ------
    InputError
        Naming the file, line and column: no table, ragged rows, a cell that is not a number,
        unknown units, a missing freq or T column, negative weights, NaN / non-positive T or
        sigma in an unflagged channel, frequencies not increasing.
    """
    p = Path(path)
    lines = _text_lines(p)
    layout = _table_layout(p, lines, dict(columns or {}))
    arr, lines_arr = _table_rows(p, lines, layout)
    return _checked_spectrum(p, arr, lines_arr, layout)


@dataclass(frozen=True)
class _Layout:
    """Where the table of a text spectrum starts and which column holds which role."""

    sep: str | None
    start: int
    labels: list[str]
    found: dict[str, int]
    exps: dict[str, int]
    units: dict[str, str]


def _text_lines(p: Path) -> list[str]:
    """The lines of a UTF-8 text file (a BOM is dropped)."""
    if not p.is_file():
        raise InputError(f"data file {str(p)!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{str(p)!r} is not a text file ({exc})") from exc
    return text.splitlines()


def _header(lines: list[str], first: int, sep: str | None,
            cells: list[str]) -> tuple[list[str], int | None, int]:
    """The header cells, the header's line index (or None) and the first data line index.

    The header is the first table line when it is not all numbers, else a ``#`` comment just
    before the first line with one non-numeric name per column.
    """
    sample = lines[first]
    if not all(_is_number(c) for c in cells if c != ""):
        return _header_cells(sample, sep), first, first + 1
    prev = first - 1
    while prev >= 0 and not lines[prev].strip():
        prev -= 1
    if prev >= 0 and lines[prev].lstrip().startswith("#"):
        cand = _header_cells(lines[prev].lstrip()[1:], sep)
        if len(cand) == len(cells) and not any(_is_number(c) for c in cand):
            return cand, prev, first
    return [], None, first


def _table_layout(p: Path, lines: list[str], cols: dict[str, str | int]) -> _Layout:
    """Separator, header, the column of each role and its unit (see the module docstring)."""
    # first table line (not blank, not a comment) and the comment just before it
    first = next((i for i, ln in enumerate(lines) if ln.strip() and not
                  ln.lstrip().startswith("#")), None)
    if first is None:
        raise InputError(f"{str(p)!r} holds no table (only blank or # comment lines)")
    sample = lines[first]
    sep = "," if "," in sample else "\t" if "\t" in sample else None
    cells = _split(sample, sep)
    names_raw, header_line, start = _header(lines, first, sep, cells)
    where_h = f"{str(p)!r}, line {header_line + 1}" if header_line is not None else str(p)
    if names_raw:
        parsed = [parse_name(c) for c in names_raw]
        names = [n for n, _ in parsed]
        found = _find_roles(names, cols, where_h)
    else:
        parsed = [(f"column {i}", None) for i in range(len(cells))]
        names = [n for n, _ in parsed]
        if cols:
            found = _find_roles(names, {k: v for k, v in cols.items()}, str(p))
        else:
            if not 2 <= len(cells) <= 4:
                raise InputError(f"{str(p)!r}, line {first + 1}: {len(cells)} columns and no "
                                 "header; without a header the columns are freq, T[, sigma"
                                 "[, weight]] (or name them with data.columns)")
            found = {r: i for r, i in zip(ROLES, range(len(cells)), strict=False)}
    for role in ("freq", "t"):
        if role not in found:
            raise InputError(f"{where_h}: no {role} column among {', '.join(names)}; expected "
                             f"one of {', '.join(ALIASES[role])} or data.columns.{role}")
    labels = [c.strip() for c in names_raw] if names_raw else names  # as written, for errors
    exps: dict[str, int] = {}
    units: dict[str, str] = {}
    for role, i in found.items():
        exps[role], units[role] = _unit_exponent(role, parsed[i][1], where_h, labels[i])
    return _Layout(sep, start, labels, found, exps, units)


def _table_rows(p: Path, lines: list[str],
                lay: _Layout) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The values of each role in SI-scaled units and the 1-based line number of each row."""
    ncol = len(lay.labels)
    values: dict[str, list[float]] = {r: [] for r in lay.found}
    line_no: list[int] = []
    for k in range(lay.start, len(lines)):
        ln = lines[k]
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        row = _split(ln, lay.sep)
        if len(row) != ncol:
            raise InputError(f"{str(p)!r}, line {k + 1}: {len(row)} columns, expected {ncol} "
                             f"({', '.join(lay.labels)})")
        for role, i in lay.found.items():
            where = f"{str(p)!r}, line {k + 1}, column {lay.labels[i]!r}"
            values[role].append(_value(row[i], lay.exps[role], where))
        line_no.append(k + 1)
    if not line_no:
        raise InputError(f"{str(p)!r} has a header but no data rows")
    return {r: np.asarray(v, dtype=float) for r, v in values.items()}, np.asarray(line_no)


def _checked_spectrum(p: Path, arr: dict[str, np.ndarray], lines_arr: np.ndarray,
                      lay: _Layout) -> TextSpectrum:
    """The spectrum, after checking weights, frequencies, T and sigma row by row."""
    nrow = lines_arr.size
    weights = arr.get("weight", np.ones(nrow))

    def fail(mask: np.ndarray, role: str, what: str) -> None:
        j = int(np.flatnonzero(mask)[0])
        raise InputError(f"{str(p)!r}, line {lines_arr[j]}, column "
                         f"{lay.labels[lay.found[role]]!r}: {what}")

    if not np.all(np.isfinite(weights)) or np.any(weights < 0):
        fail(~(np.isfinite(weights) & (weights >= 0)), "weight",
             "weights must be finite and >= 0 (0 = flagged)")
    good = weights > 0
    freq = arr["freq"]
    if not np.all(np.isfinite(freq)) or np.any(freq <= 0):
        fail(~(np.isfinite(freq) & (freq > 0)), "freq", "frequencies must be finite and > 0")
    if np.any(np.diff(freq) <= 0):
        j = int(np.flatnonzero(np.diff(freq) <= 0)[0]) + 1
        fail(np.arange(nrow) == j, "freq", f"frequencies must increase ({freq[j - 1]:g} then "
             f"{freq[j]:g} MHz)")
    t = arr["t"]
    bad_t = good & ~(np.isfinite(t) & (t > 0))
    if np.any(bad_t):
        fail(bad_t, "t", f"T = {t[bad_t][0]!r} in an unflagged channel; T must be finite and "
             "> 0 K unless the channel's weight is 0")
    sigma = arr.get("sigma")
    if sigma is not None:
        bad_s = good & ~(np.isfinite(sigma) & (sigma > 0))
        if np.any(bad_s):
            fail(bad_s, "sigma", f"sigma = {sigma[bad_s][0]!r} in an unflagged channel; sigma "
                 "must be finite and > 0 K")
    if not np.any(good):
        raise InputError(f"{str(p)!r}: every channel is flagged (weight 0)")
    return TextSpectrum(freq_mhz=freq, t_k=t, sigma_k=sigma, weights=weights, lines=lines_arr,
                        columns={r: lay.labels[i] for r, i in lay.found.items()},
                        units=lay.units)
