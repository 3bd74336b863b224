"""Reading HEALPix FITS maps: ordering, frame and bad-pixel policy.

Any HEALPix FITS map (a binary table with ``PIXTYPE = 'HEALPIX'`` or a valid pixel count, in
RING or NESTED order, at any nside) is accepted. The ordering and the frame come from the
header (``ORDERING``, ``COORDSYS``) unless a setting overrides them. Pixels that are UNSEEN or
NaN are an error unless a fill policy is chosen.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError, plain

FRAMES = {"G": "galactic", "C": "equatorial", "Q": "equatorial", "E": "ecliptic"}
FILL_POLICIES = ("error", "mean", "neighbours")


@dataclass(frozen=True)
class HealpixMap:
    """A HEALPix map in RING order as read from a file.

    Attributes
    ----------
    values : ndarray, shape (n_maps, 12 nside^2)
        Pixel values, RING order (one row per column of the file).
    nside : int
        HEALPix resolution.
    frame : str
        ``"galactic"``, ``"equatorial"`` or ``"ecliptic"``.
    header : dict
        Header cards of the table extension.
    path : str
        Where it came from.
    """

    values: FloatArray
    nside: int
    frame: str
    header: dict[str, Any]
    path: str


def _healpix_hdu(path: Path) -> tuple[int, dict[str, Any]]:
    """Index and header cards of the first binary table; astropy's warnings go into errors."""
    from astropy.io import fits

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with fits.open(path, memmap=False) as hdul:
                for i, hdu in enumerate(hdul):
                    if isinstance(hdu, fits.BinTableHDU):
                        return i, {k: hdu.header[k] for k in hdu.header if k}
        except OSError as exc:
            raise InputError(f"{plain(str(path))} is not a readable FITS file: "
                             f"{_one_line(str(exc))}{_fits_notes(caught)}") from exc
    raise InputError(f"{plain(str(path))} is not a HEALPix map: it has no binary-table "
                     f"extension (HEALPix FITS maps store pixels in a BINTABLE)"
                     f"{_fits_notes(caught)}")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _fits_notes(caught: list[warnings.WarningMessage]) -> str:
    """``"; astropy: <warning>; <warning>"`` of the distinct warnings, on one line."""
    notes = list(dict.fromkeys(_one_line(str(w.message)) for w in caught))
    return "; astropy: " + "; ".join(notes) if notes else ""


def read_healpix_map(path: str | os.PathLike[str], *, ordering: str = "auto",
                     frame: str = "auto", fill: str = "error", field: str = "sky.map",
                     default_frame: str = "galactic") -> HealpixMap:
    """Read every column of a HEALPix FITS map and convert it to RING order.

    Parameters
    ----------
    path : path
        FITS file.
    ordering : {"auto", "RING", "NESTED"}
        Pixel ordering; ``"auto"`` reads ``ORDERING`` from the header.
    frame : {"auto", "galactic", "equatorial", "ecliptic"}
        Frame; ``"auto"`` reads ``COORDSYS`` (``default_frame`` when it is absent).
    fill : {"error", "mean", "neighbours"}
        UNSEEN/NaN pixels: raise, replace by the mean of the valid pixels, or fill
        iteratively with the mean of valid neighbours.
    field : str
        Setting name used in error messages.
    default_frame : str
        Frame assumed when the header has no ``COORDSYS`` and ``frame="auto"``.

    Returns
    -------
    HealpixMap

    Raises
    ------
    InputError
        Missing file, not a HEALPix map, unknown ordering, or bad pixels with ``fill="error"``.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputError(f"{field}: file {plain(str(p))} does not exist")
    if fill not in FILL_POLICIES:
        raise ConfigError("sky.fill", fill, f"one of {FILL_POLICIES}")
    hdu_index, header = _healpix_hdu(p)
    pixtype = str(header.get("PIXTYPE", "")).strip().upper()
    if pixtype and pixtype != "HEALPIX":
        raise InputError(f"{field}: {plain(str(p))} is not a HEALPix map (PIXTYPE = "
                         f"{plain(pixtype)})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            raw = hp.read_map(str(p), field=None, nest=None, hdu=hdu_index, dtype=np.float64)
    except Exception as exc:  # healpy raises many types for malformed tables
        raise InputError(f"{field}: {plain(str(p))} is not a HEALPix map: {exc}") from exc
    data = np.atleast_2d(np.asarray(raw, dtype=float))
    npix = data.shape[1]
    if not hp.isnpixok(npix):
        raise InputError(f"{field}: {plain(str(p))} is not a HEALPix map: {npix} pixels is not "
                         "12 nside^2 for a power-of-two nside")
    nside = hp.npix2nside(npix)
    order = _ordering(ordering, header, p, field)
    if order == "NESTED":
        data = np.stack([hp.reorder(row, n2r=True) for row in data])
    return HealpixMap(values=_fill(data, nside, fill, p, field), nside=nside,
                      frame=_frame(frame, header, default_frame), header=header, path=str(p))


def _ordering(setting_value: str, header: dict[str, Any], path: Path, field: str) -> str:
    if setting_value in ("RING", "NESTED"):
        return setting_value
    if setting_value != "auto":
        raise ConfigError("sky.ordering", setting_value, "'auto', 'RING' or 'NESTED'")
    order = str(header.get("ORDERING", "")).strip().upper()
    if order.startswith("NEST"):
        return "NESTED"
    if order == "RING":
        return "RING"
    raise InputError(f"{field}: {plain(str(path))} has no usable ORDERING keyword "
                     f"({plain(order)}); set the ordering explicitly (sky.ordering = 'RING' or "
                     "'NESTED')")


def _frame(setting_value: str, header: dict[str, Any], default: str) -> str:
    if setting_value != "auto":
        return setting_value
    code = str(header.get("COORDSYS", "")).strip().upper()[:1]
    return FRAMES.get(code, default)


def _fill(data: FloatArray, nside: int, policy: str, path: Path, field: str) -> FloatArray:
    bad = ~np.isfinite(data) | np.isclose(data, hp.UNSEEN, rtol=1e-6, atol=0)
    if not bad.any():
        return data
    if policy == "error":
        n_bad = int(bad.sum())
        raise InputError(f"{field}: {plain(str(path))} has {n_bad} UNSEEN/NaN pixel(s) of "
                         f"{data.size}; choose a fill policy (sky.fill = 'mean' or "
                         "'neighbours') or give a complete map")
    out = np.where(bad, np.nan, data)
    for row, mask in zip(out, bad):
        if mask.all():
            raise InputError(f"{field}: {plain(str(path))} has no valid pixel in a column")
        if policy == "mean":
            row[mask] = np.nanmean(row)
        else:
            _fill_neighbours(row, nside)
    return out


def _fill_neighbours(row: FloatArray, nside: int) -> None:
    """Fill NaNs in place with the mean of valid neighbours, repeated until none is left."""
    while np.isnan(row).any():
        holes = np.nonzero(np.isnan(row))[0]
        neigh = hp.get_all_neighbours(nside, holes)  # (8, n_holes), -1 where none
        vals = np.where(neigh >= 0, row[np.clip(neigh, 0, None)], np.nan)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            means = np.nanmean(vals, axis=0)
        ok = np.isfinite(means)
        row[holes[ok]] = means[ok]


def regrid(values: FloatArray, nside_out: int) -> FloatArray:
    """Change the resolution of RING maps (``healpy.ud_grade``: block mean or copy).

    Parameters
    ----------
    values : ndarray, shape (n_maps, n_pix_in)
        RING-ordered maps.
    nside_out : int
        Target resolution.

    Returns
    -------
    ndarray, shape (n_maps, 12 nside_out^2)
    """
    nside_in = hp.npix2nside(values.shape[-1])
    if nside_in == nside_out:
        return values
    return np.atleast_2d(hp.ud_grade(values, nside_out, order_in="RING", order_out="RING"))
