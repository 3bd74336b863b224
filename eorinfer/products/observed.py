"""The observed-spectrum product: a spectrum to fit, its noise contract, and its file formats.

An :class:`ObservedSpectrum` carries the frequencies, temperatures and noise sd of a spectrum,
and, typed, the two per-channel quantities the noise model is built from: the relative
radiometer noise ``delta_rel`` (Delta_rel(nu), sigma = T Delta_rel) and the channel
``weights`` of a measured spectrum (sigma scales as 1 / sqrt(weight)).

netCDF layout (``data.nc``, engine h5netcdf):

=============  ========  =============================================================
variable       dims      meaning
=============  ========  =============================================================
freq_mhz       (freq,)   channel centres, MHz (coordinate)
t_k            (freq,)   measured (or mock) antenna temperature, K
sigma_k        (freq,)   noise sd, K
rel_noise      (freq,)   Delta_rel (optional; :attr:`ObservedSpectrum.delta_rel`)
weights        (freq,)   channel weights (optional; measured spectra)
signal_mk      (freq,)   injected 21 cm signal, mK (optional; mock data)
t_fg_k         (freq,)   noiseless sky, K (optional; mock data)
=============  ========  =============================================================

Attributes: ``truth`` (JSON), ``meta`` (JSON), ``eorinfer_version``.

LST-resolved spectra (:class:`LSTSpectra`, K LST bins fitted jointly,
:mod:`eorinfer.inference.joint_lst`) use the same file with an ``lst`` dimension:
``t_k``, ``sigma_k``, ``rel_noise`` and ``t_fg_k`` are (lst, freq), the coordinate
``lst_hours`` (lst,) holds the bin centres in hours, ``signal_mk`` stays (freq,) (one signal)
and the attribute ``lst_bins`` = K. :func:`read_observed_fields` returns such a file's fields
with ``lst_hours``; :func:`lst_spectra_from_fields` makes the container. A netCDF with
``t_ant_k`` instead of ``t_k`` (a simulated spectrum) and a text table nu [MHz], T [K][,
sigma [K]] read too; both may lack sigma, which the inference layer then derives from a
configuration (:func:`eorinfer.pipeline.observed_data.read_spectrum_data`).

LST text format
---------------
K LST bins as text (:func:`write_lst_text`, read by :func:`read_observed_fields`): a header
line naming the columns ``lst_h nu_mhz t_k [sigma_k [delta_rel]]`` (optionally after ``#``),
then one block of rows per LST bin, every row of a block with the bin's centre in
``lst_h``; blank lines and other ``#`` comments are ignored (the writer's comments give the
units: LST h, frequency MHz, temperatures K, delta_rel dimensionless, and ``# truth =`` the
injected values as JSON, read back). The reader checks that every bin has the same channels
and that the K centres are equally spaced by 24 / K h (equal widths covering the day, the
simulator's bins are (k + 1/2) 24 / K), naming the offending line otherwise. Numbers are
written with 17 significant digits, so a file read back gives the same floats.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import InputError
from eorinfer.utils.io import load_netcdf, write_netcdf

#: Per-channel entries of ``meta`` stored as netCDF variables (the injection's truth).
META_PER_CHANNEL = ("signal_mk", "t_fg_k")
#: Entries of a measured spectrum's ``meta`` read back from the netCDF ``meta`` attribute.
MEASURED_KEYS = ("measured", "n_flagged", "flagged_mhz", "flagged_lines", "sigma_source",
                 "noise_model", "columns", "units", "data_file")
NETCDF_SUFFIXES = (".nc", ".h5", ".nc4")


def check_spectrum(freq_mhz: FloatArray, t_k: FloatArray, field: str = "data") -> None:
    """Raise :class:`InputError` on NaN / non-positive temperatures or a bad grid."""
    freq = np.asarray(freq_mhz, float)
    t = np.asarray(t_k, float)
    if freq.ndim != 1 or t.shape != freq.shape:
        raise InputError(f"{field}: temperature shape {t.shape} does not match the "
                         f"frequency grid {freq.shape}")
    if not np.all(np.isfinite(t)):
        bad = freq[~np.isfinite(t)]
        raise InputError(f"{field}: temperatures must be finite; NaN/inf at {bad[:5]} MHz")
    if np.any(t <= 0):
        bad = freq[t <= 0]
        raise InputError(f"{field}: temperatures must be > 0 K; non-positive at {bad[:5]} MHz")
    if not np.all(np.isfinite(freq)) or np.any(freq <= 0) or np.any(np.diff(freq) <= 0):
        raise InputError(f"{field}: frequencies must be finite, > 0 MHz and increasing")


def _per_channel(value: Any, n: int, name: str) -> FloatArray | None:
    if value is None:
        return None
    arr = np.asarray(value, float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"data: {name} must be finite with shape ({n},), got shape {arr.shape}")
    return arr


@dataclass(frozen=True)
class ObservedSpectrum:
    """A spectrum to fit.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Channel centres in MHz.
    t_k : ndarray, shape (n_freq,)
        Measured (or mock) antenna temperature in K.
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K (the one used to draw the mock noise, or given with the data).
    truth : dict or None
        Injected values (signal parameters by name, foreground ``a0..an`` of the noiseless
        spectrum's least-squares fit); None for real data.
    meta : dict
        ``signal_mk`` (injected dT_b, mK, shape (n_freq,)), ``t_fg_k`` (noiseless sky, K),
        labels and, for measured data, the flagging record.
    delta_rel : ndarray, shape (n_freq,), or None
        Relative radiometer noise Delta_rel(nu) (dimensionless, sigma = T Delta_rel); None
        when sigma was given directly.
    weights : ndarray, shape (n_freq,), or None
        Channel weights of a measured spectrum (sigma scales as 1 / sqrt(weight)); None for
        mock data (all channels weigh 1).
    """

    freq_mhz: FloatArray
    t_k: FloatArray
    sigma_k: FloatArray
    truth: dict[str, float] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    delta_rel: FloatArray | None = None
    weights: FloatArray | None = None

    def __post_init__(self) -> None:
        check_spectrum(self.freq_mhz, self.t_k, "data")
        s = np.broadcast_to(np.asarray(self.sigma_k, float), np.shape(self.t_k)).copy()
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise InputError("data: sigma_k must be finite and > 0 K in every channel")
        object.__setattr__(self, "sigma_k", s)
        n = int(np.size(self.t_k))
        object.__setattr__(self, "delta_rel", _per_channel(self.delta_rel, n, "delta_rel"))
        object.__setattr__(self, "weights", _per_channel(self.weights, n, "weights"))

    @property
    def rel_noise(self) -> FloatArray:
        """Delta_rel(nu), shape (n_freq,): :attr:`delta_rel`, else sigma / T."""
        return self.delta_rel if self.delta_rel is not None else self.sigma_k / self.t_k

    @property
    def channel_weights(self) -> FloatArray:
        """Channel weights, shape (n_freq,) (ones for mock data)."""
        return np.ones(np.shape(self.t_k)) if self.weights is None else self.weights


def _per_bin(value: Any, shape: tuple[int, int], name: str) -> FloatArray | None:
    if value is None:
        return None
    arr = np.asarray(value, float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputError(f"data: {name} must be finite with shape {shape} (lst, freq), got "
                         f"shape {arr.shape}")
    return arr


@dataclass(frozen=True)
class LSTSpectra:
    """K LST-binned spectra of one drift scan, fitted jointly (one 21 cm signal).

    Bin k is the spectrum averaged over the k-th of K equal LST intervals, so each bin has
    1/K of the integration time. :meth:`bin` gives bin k as an :class:`ObservedSpectrum`
    (what a single-bin likelihood takes).

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Channel centres in MHz.
    lst_hours : ndarray, shape (K,)
        LST bin centres in hours.
    t_k : ndarray, shape (K, n_freq)
        Measured (or mock) antenna temperature of each bin in K.
    sigma_k : ndarray, shape (K, n_freq)
        Noise sd of each bin in K.
    truth : dict or None
        Injected values: the signal parameters by name, and each bin's foreground
        coefficients as ``<name>_lst<k>`` (``a0`` for K = 1).
    meta : dict
        ``signal_mk`` (injected dT_b, mK, shape (n_freq,)), ``t_fg_k`` (noiseless sky of each
        bin, K, shape (K, n_freq)), labels.
    delta_rel : ndarray, shape (K, n_freq), or None
        Relative radiometer noise of each bin (sigma = T Delta_rel).
    weights : None
        Channel weights (measured spectra only; always None here, kept so that code reading
        ``data.weights`` works on both containers).
    """

    freq_mhz: FloatArray
    lst_hours: FloatArray
    t_k: FloatArray
    sigma_k: FloatArray
    truth: dict[str, float] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    delta_rel: FloatArray | None = None
    weights: FloatArray | None = None

    def __post_init__(self) -> None:
        freq = np.asarray(self.freq_mhz, float)
        lst = np.atleast_1d(np.asarray(self.lst_hours, float))
        t = np.asarray(self.t_k, float)
        shape = (lst.size, freq.size)
        if lst.ndim != 1 or lst.size < 1 or t.shape != shape:
            raise InputError(f"data: LST-resolved temperatures must have shape (lst, freq) = "
                             f"{shape}, got {t.shape}")
        if not np.all(np.isfinite(lst)):
            raise InputError("data: lst_hours must be finite")
        for k in range(lst.size):
            check_spectrum(freq, t[k], f"data (LST bin {k})")
        s = np.broadcast_to(np.asarray(self.sigma_k, float), shape).copy()
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise InputError("data: sigma_k must be finite and > 0 K in every channel and bin")
        if self.weights is not None:
            raise InputError("data: LST-resolved spectra carry no channel weights")
        object.__setattr__(self, "freq_mhz", freq)
        object.__setattr__(self, "lst_hours", lst)
        object.__setattr__(self, "t_k", t)
        object.__setattr__(self, "sigma_k", s)
        object.__setattr__(self, "delta_rel", _per_bin(self.delta_rel, shape, "delta_rel"))

    @property
    def n_bins(self) -> int:
        """K, the number of LST bins."""
        return int(self.lst_hours.size)

    @property
    def rel_noise(self) -> FloatArray:
        """Delta_rel of each bin, shape (K, n_freq): :attr:`delta_rel`, else sigma / T."""
        return self.delta_rel if self.delta_rel is not None else self.sigma_k / self.t_k

    @property
    def channel_weights(self) -> FloatArray:
        """Channel weights, shape (n_freq,) (ones)."""
        return np.ones(self.freq_mhz.shape)

    def select(self, keep: np.ndarray) -> LSTSpectra:
        """The channels ``keep`` (bool, shape (n_freq,)) of every bin.

        Per-channel ``meta`` entries (``signal_mk`` (freq,), ``t_fg_k`` (lst, freq)) are cut
        the same way.
        """
        keep = np.asarray(keep, bool)
        if keep.shape != self.freq_mhz.shape:
            raise InputError(f"data: a channel selection of shape {self.freq_mhz.shape} is "
                             f"needed, got {keep.shape}")
        if np.all(keep):
            return self
        meta = dict(self.meta)
        if "signal_mk" in meta:
            meta["signal_mk"] = np.asarray(meta["signal_mk"], float)[keep].tolist()
        if "t_fg_k" in meta:
            meta["t_fg_k"] = np.asarray(meta["t_fg_k"], float)[:, keep].tolist()
        return LSTSpectra(freq_mhz=self.freq_mhz[keep], lst_hours=self.lst_hours,
                          t_k=self.t_k[:, keep], sigma_k=self.sigma_k[:, keep],
                          truth=self.truth, meta=meta,
                          delta_rel=None if self.delta_rel is None else self.delta_rel[:, keep])

    def bin(self, k: int) -> ObservedSpectrum:
        """Bin ``k`` as an :class:`ObservedSpectrum` (its truth: shared and bin-k values)."""
        truth = None
        if self.truth is not None:
            tag = f"_lst{k}"
            truth = {n: v for n, v in self.truth.items() if "_lst" not in n}
            truth.update({n[: -len(tag)]: v for n, v in self.truth.items() if n.endswith(tag)})
        meta = {key: v for key, v in self.meta.items() if key != "t_fg_k"}
        if "t_fg_k" in self.meta:
            meta["t_fg_k"] = np.asarray(self.meta["t_fg_k"], float)[k].tolist()
        meta.update(lst_bin=int(k), lst_hours=float(self.lst_hours[k]))
        return ObservedSpectrum(freq_mhz=self.freq_mhz, t_k=self.t_k[k],
                                sigma_k=self.sigma_k[k], truth=truth, meta=meta,
                                delta_rel=None if self.delta_rel is None else self.delta_rel[k])


def lst_spectra_from_fields(fields: dict[str, Any]) -> LSTSpectra:
    """An :class:`LSTSpectra` from :func:`read_observed_fields` of an LST-resolved file."""
    keys = ("freq_mhz", "lst_hours", "t_k", "sigma_k", "truth", "meta", "delta_rel")
    return LSTSpectra(**{k: fields[k] for k in keys if k in fields})


def _write_lst(data: LSTSpectra, path: str | os.PathLike[str]) -> Path:
    """:func:`write_observed_spectrum` of an :class:`LSTSpectra` (the ``lst`` layout)."""
    import xarray as xr

    from eorinfer.utils.provenance import provenance

    meta = {k: v for k, v in data.meta.items() if k not in META_PER_CHANNEL}
    two = ("lst", "freq")
    dvars: dict[str, Any] = {"t_k": (two, data.t_k), "sigma_k": (two, data.sigma_k)}
    if data.delta_rel is not None:
        dvars["rel_noise"] = (two, data.delta_rel)
    if "t_fg_k" in data.meta:
        dvars["t_fg_k"] = (two, np.asarray(data.meta["t_fg_k"], float))
    if "signal_mk" in data.meta:
        dvars["signal_mk"] = (("freq",), np.asarray(data.meta["signal_mk"], float))
    ds = xr.Dataset(dvars, coords={"freq_mhz": (("freq",), data.freq_mhz),
                                   "lst_hours": (("lst",), data.lst_hours)},
                    attrs={"truth": json.dumps(data.truth), "meta": json.dumps(meta, default=str),
                           "lst_bins": int(data.n_bins),
                           "eorinfer_version": provenance()["eorinfer_version"]})
    ds["lst_hours"].attrs["units"] = "h"
    return write_netcdf(ds, path)


def write_observed_spectrum(data: ObservedSpectrum | LSTSpectra,
                            path: str | os.PathLike[str]) -> Path:
    """Write an :class:`ObservedSpectrum` to netCDF atomically (layout: module docstring).

    Read it back with :func:`read_observed_fields` (or
    :func:`eorinfer.pipeline.observed_data.read_spectrum_data`). An :class:`LSTSpectra` is
    written with an ``lst`` dimension (module docstring).
    """
    if isinstance(data, LSTSpectra):
        return _write_lst(data, path)
    import xarray as xr

    from eorinfer.utils.provenance import provenance

    meta = {k: v for k, v in data.meta.items() if k not in META_PER_CHANNEL}
    dvars: dict[str, Any] = {"t_k": (("freq",), np.asarray(data.t_k)),
                             "sigma_k": (("freq",), np.asarray(data.sigma_k))}
    typed = {"rel_noise": data.delta_rel, "weights": data.weights}
    for key, value in typed.items():
        if value is not None:
            dvars[key] = (("freq",), np.asarray(value, float))
    for key in META_PER_CHANNEL:
        if key in data.meta:
            dvars[key] = (("freq",), np.asarray(data.meta[key], float))
    ds = xr.Dataset(dvars, coords={"freq_mhz": (("freq",), np.asarray(data.freq_mhz))},
                    attrs={"truth": json.dumps(data.truth), "meta": json.dumps(meta, default=str),
                           "eorinfer_version": provenance()["eorinfer_version"]})
    return write_netcdf(ds, path)


def _read_netcdf(p: Path) -> dict[str, Any]:
    out: dict[str, Any] = {"truth": None, "meta": {"source": str(p)}, "sigma_k": None}
    with load_netcdf(p, "data file") as ds:
        if "freq_mhz" not in ds.coords and "freq_mhz" not in ds:
            raise InputError(f"{str(p)!r} has no freq_mhz")
        out["freq_mhz"] = ds["freq_mhz"].values.astype(float)
        key = "t_k" if "t_k" in ds else "t_ant_k" if "t_ant_k" in ds else None
        if key is None:
            raise InputError(f"{str(p)!r} has neither t_k nor t_ant_k")
        out["t_k"] = ds[key].values.astype(float)
        if ds[key].ndim == 2:  # an LST-resolved spectrum (lst, freq)
            if "lst_hours" not in ds:
                raise InputError(f"{str(p)!r}: a two-dimensional {key} needs lst_hours")
            out["lst_hours"] = ds["lst_hours"].values.astype(float)
        if "sigma_k" in ds:
            out["sigma_k"] = ds["sigma_k"].values.astype(float)
        for var, name in (("rel_noise", "delta_rel"), ("weights", "weights")):
            if var in ds:
                out[name] = ds[var].values.astype(float)
        for extra in META_PER_CHANNEL:
            if extra in ds:
                out["meta"][extra] = ds[extra].values.astype(float).tolist()
        if "meta" in ds.attrs:  # what a measured spectrum carries besides its channels
            stored = json.loads(ds.attrs["meta"])
            out["meta"].update({k: stored[k] for k in MEASURED_KEYS if k in stored})
        if "truth" in ds.attrs:
            out["truth"] = json.loads(ds.attrs["truth"]) or None
    return out


LST_TEXT_COLUMNS = ("lst_h", "nu_mhz", "t_k", "sigma_k", "delta_rel")
LST_TEXT_UNITS = ("h", "MHz", "K", "K", "dimensionless")


def write_lst_text(data: LSTSpectra, path: str | os.PathLike[str]) -> Path:
    """Write K LST bins as text (the LST text format of the module docstring), atomically.

    Parameters
    ----------
    data : LSTSpectra
        Its ``delta_rel`` (when set) is written as a fifth column, its ``truth`` as a JSON
        comment; other ``meta`` entries are not kept.
    path : path

    Returns
    -------
    pathlib.Path
    """
    from eorinfer.utils.io import atomic_write_text

    cols = LST_TEXT_COLUMNS[:4] if data.delta_rel is None else LST_TEXT_COLUMNS
    units = ", ".join(f"{c} [{u}]" for c, u in zip(cols, LST_TEXT_UNITS, strict=False))
    lines = [f"# LST-resolved spectrum: {data.n_bins} LST bins of {24.0 / data.n_bins:g} h, "
             "one block per bin", f"# units: {units}",
             f"# truth = {json.dumps(data.truth)}", " ".join(cols)]
    for k in range(data.n_bins):
        lines.append("")
        parts = [np.full(data.freq_mhz.shape, data.lst_hours[k]), data.freq_mhz, data.t_k[k],
                 data.sigma_k[k]] + ([] if data.delta_rel is None else [data.delta_rel[k]])
        lines += [" ".join(f"{float(v):.17g}" for v in row) for row in zip(*parts, strict=True)]
    target = Path(path)
    atomic_write_text(target, "\n".join(lines) + "\n")
    return target


def _lst_header(line: str) -> list[str] | None:
    """The column names of an LST text header line, else None."""
    cells = line.strip().lstrip("#").split()
    return cells if cells and cells[0].lower() == "lst_h" else None


def is_lst_text(path: str | os.PathLike[str]) -> bool:
    """Whether a text file is in the LST text format (a header line starting ``lst_h``)."""
    p = Path(path)
    if p.suffix in NETCDF_SUFFIXES or not p.is_file():
        return False
    with open(p, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if _lst_header(line) is not None:
                return True
            if line.strip() and not line.lstrip().startswith("#"):
                return False  # a data row before any LST header
    return False


def _lst_rows(p: Path) -> tuple[list[str], list[tuple[int, list[float]]], dict[str, Any] | None]:
    """The header, the numeric rows (1-based line number, values) and the truth of a file."""
    names: list[str] | None = None
    rows: list[tuple[int, list[float]]] = []
    truth = None
    for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        text = line.strip()
        if names is None and _lst_header(text) is not None:
            names = [c.lower() for c in _lst_header(text) or []]
            if names[:3] != ["lst_h", "nu_mhz", "t_k"] or len(names) > 5 or \
                    names != list(LST_TEXT_COLUMNS[:len(names)]):
                raise InputError(f"{p}, line {i}: LST columns must be "
                                 f"{' '.join(LST_TEXT_COLUMNS[:3])} [sigma_k [delta_rel]], "
                                 f"got {' '.join(names)}")
            continue
        if text.startswith("# truth ="):
            truth = json.loads(text.partition("=")[2]) or None
        if not text or text.startswith("#"):
            continue
        if names is None:
            raise InputError(f"{p}, line {i}: a data row before the header line lst_h ...")
        cells = text.split()
        if len(cells) != len(names):
            raise InputError(f"{p}, line {i}: {len(cells)} columns, the header names "
                             f"{len(names)} ({' '.join(names)})")
        try:
            rows.append((i, [float(c) for c in cells]))
        except ValueError as exc:
            raise InputError(f"{p}, line {i}: not a number ({exc})") from exc
    if names is None or not rows:
        raise InputError(f"{p}: no LST header line (lst_h nu_mhz t_k ...) with rows under it")
    return names, rows, truth


def _read_lst_text(p: Path) -> dict[str, Any]:
    """The fields of an LST text file (see the module docstring), checked."""
    names, rows, truth = _lst_rows(p)
    blocks: list[tuple[int, list[list[float]]]] = []  # (first line, rows) per LST bin
    for line, vals in rows:
        if blocks and vals[0] == blocks[-1][1][0][0]:
            blocks[-1][1].append(vals)
            continue
        if any(vals[0] == b[1][0][0] for b in blocks):
            raise InputError(f"{p}, line {line}: LST bin {vals[0]:g} h appears again (one "
                             "block of rows per LST bin)")
        blocks.append((line, [vals]))
    arrs = [np.array(b, float) for _, b in blocks]
    n_bins, freq = len(arrs), arrs[0][:, 1]
    for (line, _), a in zip(blocks, arrs, strict=True):
        if a.shape[0] != freq.size or not np.array_equal(a[:, 1], freq):
            raise InputError(f"{p}, line {line}: LST bin {a[0, 0]:g} h has other channels "
                             f"than the first bin ({a.shape[0]} rows; every bin needs the "
                             f"same {freq.size})")
    lst = np.array([a[0, 0] for a in arrs])
    width = 24.0 / n_bins
    for k in range(n_bins):
        ok = 0.0 <= lst[k] < 24.0 and (k == 0 or abs(lst[k] - lst[k - 1] - width) < 1e-6)
        if not ok:
            raise InputError(f"{p}, line {blocks[k][0]}: LST bin centre {lst[k]:g} h; {n_bins} "
                             f"bins of equal width need centres in [0, 24) h spaced by "
                             f"24 / {n_bins} = {width:g} h in increasing order")
    cube = np.stack(arrs)  # (K, n_freq, n_col)
    col = {n: cube[:, :, j] for j, n in enumerate(names)}
    return {"freq_mhz": freq, "lst_hours": lst, "t_k": col["t_k"],
            "sigma_k": col.get("sigma_k"), **({"delta_rel": col["delta_rel"]}
                                               if "delta_rel" in col else {}),
            "truth": truth, "meta": {"source": str(p), "lst_text": True}}


def _read_table(p: Path) -> dict[str, Any]:
    try:
        arr = np.loadtxt(p, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{str(p)!r} is not a numeric table nu, T[, sigma]: {exc}") from exc
    if arr.shape[1] not in (2, 3):
        raise InputError(f"{str(p)!r} has {arr.shape[1]} columns; expected nu, T[, sigma]")
    return {"freq_mhz": arr[:, 0], "t_k": arr[:, 1],
            "sigma_k": arr[:, 2] if arr.shape[1] == 3 else None,
            "truth": None, "meta": {"source": str(p)}}


def read_observed_fields(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The fields of an :class:`ObservedSpectrum` stored in a file (layouts: module docstring).

    Returns
    -------
    dict
        The constructor's keyword arguments; ``sigma_k`` is None when the file has none.

    Raises
    ------
    InputError
        Missing file, unknown layout, NaN or non-positive temperatures.

    Notes
    -----
    An LST-resolved file (``t_k`` of dims (lst, freq), or the LST text format) gives (lst,
    freq) arrays and ``lst_hours``: make the container with :func:`lst_spectra_from_fields`.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"data file {str(p)!r} does not exist")
    if p.suffix in NETCDF_SUFFIXES:
        fields = _read_netcdf(p)
    else:
        fields = _read_lst_text(p) if is_lst_text(p) else _read_table(p)
    if "lst_hours" in fields:  # (lst, freq): each bin checked
        for k, row in enumerate(np.atleast_2d(fields["t_k"])):
            check_spectrum(fields["freq_mhz"], row, f"{p} (LST bin {k})")
        return fields
    check_spectrum(fields["freq_mhz"], fields["t_k"], str(p))
    return fields
