"""Reading a measured sky spectrum from a text table (CSV, TSV or whitespace separated).

Layouts
-------
- A header line naming the columns, a ``#`` comment that parses as a header, or no header.
- Separator and decimal mark, detected from the data rows (:func:`detect_format`): ``;``,
  tab, ``,`` or runs of blanks; decimal point or decimal comma (never with ``,`` as the
  separator). With blanks, a unit in brackets belongs to the name before it (``freq [MHz]``).
- Lines that are blank or start with ``#`` are comments, free text that is ignored, except
  a ``#`` comment that parses as a header: its first cells (as many as the rows have) are
  names among which the freq and T columns are found. In a header, free text in parentheses
  (``(mock: 13x13, 10 days)``: a group with a blank or one of ``: ; , =``) and, in a comment
  header, words after the columns are ignored.

Columns
-------
Each role is found, in this order of precedence, by

1. ``columns`` (the ``[data] columns`` table): role -> column name (case-insensitive) or
   0-based position;
2. the header names, case-insensitive, with these aliases (a prefix such as ``a:`` is
   ignored, so the EDGES ``a: Tsky [K]`` is ``tsky``; each may carry a unit suffix such as
   ``_ghz``):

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

Every error names the file, the line (1-based) and the column; errors about the table's
shape and cells also name the separator and decimal mark it was read with.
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
from eorinfer.errors import InputError, plain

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
_PAREN_RE = re.compile(r"\s*\(([^()]*)\)")
_SUFFIXES = ("_ghz", "_mhz", "_khz", "_hz", "_mk", "_k")
#: data rows looked at to detect the separator and the decimal mark
_SAMPLE_ROWS = 50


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


def _is_cell_number(token: str, decimal_comma: bool) -> bool:
    """True when a data cell reads as a number with this decimal mark."""
    if decimal_comma:
        return "." not in token and _is_number(token.replace(",", "."))
    return _is_number(token)


@dataclass(frozen=True)
class TableFormat:
    """How the cells of a table are separated and which decimal mark the numbers use.

    Attributes
    ----------
    sep : str or None
        ``","``, ``";"``, a tab, or None for runs of blanks.
    decimal_comma : bool
        True when numbers are written ``50,5`` (never together with ``sep = ","``).
    """

    sep: str | None
    decimal_comma: bool = False

    def describe(self) -> str:
        """``"columns separated by ';', decimal commas"`` and the like, for messages."""
        name = {",": "','", ";": "';'", "\t": "tabs", None: "blanks"}[self.sep]
        return f"columns separated by {name}" + (", decimal commas" if self.decimal_comma
                                                 else "")


#: the interpretations tried, in order of precedence.
_FORMATS = (TableFormat(";"), TableFormat(";", True), TableFormat("\t"),
            TableFormat("\t", True), TableFormat(","), TableFormat(None),
            TableFormat(None, True))


def _fits(line: str, fmt: TableFormat, ncol: int | None = None) -> bool:
    """True when ``line`` splits into >= 2 (or ``ncol``) cells that are all numbers.

    Empty cells count as numbers here (a gap in a data row, reported by the row reader),
    as long as one cell is a number.
    """
    cells = _split(line, fmt.sep)
    if len(cells) < 2 or (ncol is not None and len(cells) != ncol):
        return False
    filled = [c for c in cells if c != ""]
    return bool(filled) and all(_is_cell_number(c, fmt.decimal_comma) for c in filled)


def numeric_format(line: str) -> TableFormat | None:
    """The first interpretation under which ``line`` is a row of >= 2 numbers, else None."""
    return next((f for f in _FORMATS if _fits(line, f)), None)


def detect_format(rows: list[str]) -> TableFormat:
    """Separator and decimal mark of data rows (the first lines of a table, header excluded).

    The first interpretation (semicolon, tab, comma, blanks; decimal point before decimal
    comma) under which every row has the same number (>= 2) of numeric cells wins. When
    none fits them all, the one that fits the first row is used (a later row then fails with
    its line number); when none fits even that, the separator is the first of ``;``, tab,
    ``,`` present in it, else blanks.
    """
    first = rows[0]
    fits_first = [f for f in _FORMATS if _fits(first, f)]
    for fmt in fits_first:
        n = len(_split(first, fmt.sep))
        if all(_fits(r, fmt, n) for r in rows[1:]):
            return fmt
    if fits_first:
        return fits_first[0]
    sep = next((c for c in (";", "\t", ",") if c in first), None)
    return TableFormat(sep)


def strip_free_text(line: str) -> str:
    """A header line without its free text in parentheses.

    A parenthesised group holding blanks or ``: ; , =`` is a remark, not a unit
    (``sigma_k (mock: 13x13, 10 days)``); ``(GHz)`` stays, it is a unit.
    """
    def drop(m: re.Match[str]) -> str:
        return " " if re.search(r"[\s:;,=]", m.group(1).strip()) else m.group(0)

    return _PAREN_RE.sub(drop, line)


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
        for suffix in _SUFFIXES:
            if name.endswith(suffix) and len(name) > len(suffix):
                unit = suffix[1:]
                break
    return name, unit


def _base_name(name: str) -> str:
    """The name without a unit suffix (``nu_ghz`` -> ``nu``)."""
    for suffix in _SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def _is_alias(name: str, role: str | None = None) -> bool:
    """True when a normalised header name is a known name of ``role`` (of any role)."""
    roles = ROLES if role is None else (role,)
    return any(name in ALIASES[r] or _base_name(name) in ALIASES[r] for r in roles)


def _header_cells(line: str, sep: str | None) -> list[str]:
    text = strip_free_text(line)
    if sep is None:
        return [c.strip(",;") for c in _WS_HEADER_RE.findall(text) if c.strip(",;")]
    return _split(text, sep)


def _find_roles(names: list[str], columns: Mapping[str, str | int], where: str
                ) -> dict[str, int]:
    """Column index of each role present."""
    found: dict[str, int] = {}
    for role, spec in columns.items():
        if role not in ROLES:
            raise InputError(f"{where}: data.columns has an unknown role {plain(role)}; the "
                             f"roles are {', '.join(ROLES)}")
        if isinstance(spec, bool) or not isinstance(spec, int | str):
            raise InputError(f"{where}: data.columns.{role} = {plain(spec)}: expected a column "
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
                raise InputError(f"{where}: data.columns.{role} = {plain(spec)} is not a "
                                 f"column of the header ({', '.join(names)})")
            found[role] = hits[0]
    for role in ROLES:
        if role in found:
            continue
        hits = [i for i, n in enumerate(names) if _is_alias(n, role)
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
        raise InputError(f"{where}, column {plain(col)}: unknown unit [{unit}]; expected one "
                         f"of {allowed}")
    pretty = {"hz": "Hz", "khz": "kHz", "mhz": "MHz", "ghz": "GHz", "k": "K", "mk": "mK"}
    return table[key], pretty[key]


def _value(token: str, exponent: int, where: str, fmt: TableFormat) -> float:
    text = token
    if fmt.decimal_comma:
        if "." in token:
            raise InputError(_not_a_number(token, where, fmt))
        text = token.replace(",", ".")
    if exponent == 0:
        try:
            return float(text)
        except ValueError:
            raise InputError(_not_a_number(token, where, fmt)) from None
    try:
        d = Decimal(text)
    except InvalidOperation:
        raise InputError(_not_a_number(token, where, fmt)) from None
    return float(d.scaleb(exponent)) if d.is_finite() else float(d)


def _not_a_number(token: str, where: str, fmt: TableFormat) -> str:
    """The message for a cell that is not a number, with the table format read."""
    hint = ""
    if "," in token and not fmt.decimal_comma:
        hint = ("; a decimal comma is read only when every number of the table uses one "
                "and the columns are separated by ';', tabs or blanks")
    elif "." in token and fmt.decimal_comma:
        hint = "; the table mixes decimal points and decimal commas"
    return f"{where}: {plain(token)} is not a number ({fmt.describe()}{hint})"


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

    fmt: TableFormat
    start: int
    labels: list[str]
    found: dict[str, int]
    exps: dict[str, int]
    units: dict[str, str]


def _text_lines(p: Path) -> list[str]:
    """The lines of a UTF-8 text file (a BOM is dropped)."""
    if not p.is_file():
        raise InputError(f"data file {plain(str(p))} does not exist")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{plain(str(p))} is not a text file ({exc})") from exc
    return text.splitlines()


def _comment_header(p: Path, lines: list[str], k: int, fmt: TableFormat, ncol: int,
                    cols: dict[str, str | int]) -> list[str] | None:
    """The header cells of the ``#`` comment on line index ``k``, or None if it is free text.

    A comment is a header when its first ``ncol`` cells are names (not numbers) among which
    the freq and T columns are found (by the aliases or ``data.columns``); free text in
    parentheses and words after those cells are ignored, unless such a word is a column name
    (then the header and the rows disagree, an error).
    """
    text = lines[k].lstrip()[1:]
    cells = _header_cells(text, fmt.sep)
    if len(cells) < ncol and fmt.sep is not None:
        cells = _header_cells(text, None)
    if len(cells) < ncol or any(_is_number(c) for c in cells[:ncol]):
        return None
    head, extra = cells[:ncol], cells[ncol:]
    try:
        found = _find_roles([parse_name(c)[0] for c in head], cols, str(p))
    except InputError:
        return None
    if "freq" not in found or "t" not in found:
        return None
    named = [c for c in extra if _is_alias(parse_name(c)[0])]
    if named:
        raise InputError(f"{plain(str(p))}, line {k + 1}: the header names {len(cells)} "
                         f"columns ({', '.join(cells)}) but the rows have {ncol} "
                         f"({fmt.describe()})")
    return head


def _guess_sep(line: str) -> TableFormat:
    """The format of a header without data rows: the first of ';', tab, ',' in it, else blanks."""
    return TableFormat(next((c for c in (";", "\t", ",") if c in line), None))


def _table_layout(p: Path, lines: list[str], cols: dict[str, str | int]) -> _Layout:
    """Format, header, the column of each role and its unit (see the module docstring)."""
    table = [i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not table:
        raise InputError(f"{plain(str(p))} holds no table (only blank or # comment lines)")
    first = table[0]
    header_first = numeric_format(lines[first]) is None
    rows = [lines[i] for i in table[1 if header_first else 0:][:_SAMPLE_ROWS]]
    fmt = detect_format(rows) if rows else _guess_sep(lines[first])
    ncol = len(_split(rows[0], fmt.sep)) if rows else 0
    names_raw: list[str] = []
    header_line: int | None = None
    if header_first:
        names_raw, header_line = _header_cells(lines[first], fmt.sep), first
    else:
        for k in range(first - 1, -1, -1):
            if lines[k].strip():
                head = _comment_header(p, lines, k, fmt, ncol, cols)
                if head is not None:
                    names_raw, header_line = head, k
                    break
    start = first + 1 if header_first else first
    where_h = f"{plain(str(p))}, line {header_line + 1}" if header_line is not None else \
        plain(str(p))
    if names_raw:
        parsed = [parse_name(c) for c in names_raw]
        names = [n for n, _ in parsed]
        found = _find_roles(names, cols, where_h)
    else:
        parsed = [(f"column {i}", None) for i in range(ncol)]
        names = [n for n, _ in parsed]
        found = _positional_roles(p, names, cols, first, fmt)
    for role in ("freq", "t"):
        if role not in found:
            raise InputError(f"{where_h}: no {role} column among {', '.join(names)} "
                             f"({fmt.describe()}); expected one of {', '.join(ALIASES[role])} "
                             f"or data.columns.{role}")
    labels = [c.strip() for c in names_raw] if names_raw else names  # as written, for errors
    exps: dict[str, int] = {}
    units: dict[str, str] = {}
    for role, i in found.items():
        exps[role], units[role] = _unit_exponent(role, parsed[i][1], where_h, labels[i])
    return _Layout(fmt, start, labels, found, exps, units)


def _positional_roles(p: Path, names: list[str], cols: dict[str, str | int], first: int,
                      fmt: TableFormat) -> dict[str, int]:
    """The roles of a table without a header: ``data.columns``, else freq, T[, sigma[, w]]."""
    if cols:
        return _find_roles(names, cols, plain(str(p)))
    if not 2 <= len(names) <= 4:
        raise InputError(f"{plain(str(p))}, line {first + 1}: {len(names)} columns "
                         f"({fmt.describe()}) and no header; without a header the columns are "
                         "freq, T[, sigma[, weight]] (or name them with data.columns)")
    return {r: i for r, i in zip(ROLES, range(len(names)), strict=False)}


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
        row = _split(ln, lay.fmt.sep)
        if len(row) != ncol:
            hint = ("; if the numbers use decimal commas, separate the columns with ';' or "
                    "tabs" if lay.fmt.sep == "," and len(row) > ncol else "")
            raise InputError(f"{plain(str(p))}, line {k + 1}: {len(row)} columns, expected "
                             f"{ncol} ({', '.join(lay.labels)}; {lay.fmt.describe()}){hint}")
        for role, i in lay.found.items():
            where = f"{plain(str(p))}, line {k + 1}, column {plain(lay.labels[i])}"
            values[role].append(_value(row[i], lay.exps[role], where, lay.fmt))
        line_no.append(k + 1)
    if not line_no:
        raise InputError(f"{plain(str(p))} has a header but no data rows")
    return {r: np.asarray(v, dtype=float) for r, v in values.items()}, np.asarray(line_no)


def _checked_spectrum(p: Path, arr: dict[str, np.ndarray], lines_arr: np.ndarray,
                      lay: _Layout) -> TextSpectrum:
    """The spectrum, after checking weights, frequencies, T and sigma row by row."""
    nrow = lines_arr.size
    weights = arr.get("weight", np.ones(nrow))

    def fail(mask: np.ndarray, role: str, what: str) -> None:
        j = int(np.flatnonzero(mask)[0])
        raise InputError(f"{plain(str(p))}, line {lines_arr[j]}, column "
                         f"{plain(lay.labels[lay.found[role]])}: {what}")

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
        fail(bad_t, "t", f"T = {plain(t[bad_t][0])} in an unflagged channel; T must be finite and "
             "> 0 K unless the channel's weight is 0")
    sigma = arr.get("sigma")
    if sigma is not None:
        bad_s = good & ~(np.isfinite(sigma) & (sigma > 0))
        if np.any(bad_s):
            fail(bad_s, "sigma", f"sigma = {plain(sigma[bad_s][0])} in an unflagged channel; sigma "
                 "must be finite and > 0 K")
    if not np.any(good):
        raise InputError(f"{plain(str(p))}: every channel is flagged (weight 0)")
    return TextSpectrum(freq_mhz=freq, t_k=t, sigma_k=sigma, weights=weights, lines=lines_arr,
                        columns={r: lay.labels[i] for r, i in lay.found.items()},
                        units=lay.units)
