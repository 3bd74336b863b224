"""User-supplied beam cubes: one HEALPix power map per frequency, in a FITS file.

File format (what :func:`write_beam_cube` writes and :meth:`CubeBeam.from_fits` reads):

- the first binary-table extension holds one HEALPix map per column (RING or NESTED, as
  the ``ORDERING`` keyword says), all at the same nside;
- the maps are in the **topocentric** frame of :mod:`eorinfer.geometry`: HEALPix theta is
  the zenith angle and phi the azimuth from east towards north; values are power (any
  normalisation, >= 0); pixels below the horizon are ignored;
- the frequency of column i (1-based) is the header keyword ``FREQi`` in MHz, or, when those
  are absent, row i of the column ``FREQ_MHZ`` of an extension named ``FREQS``.

Between two tabulated frequencies the power is interpolated linearly in frequency (and
bilinearly in direction, ``healpy.get_interp_weights``); a frequency outside the covered range
is an error, never an extrapolation.
"""

from __future__ import annotations

import os
from pathlib import Path

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.errors import InputError

FREQ_TOL_MHZ = 1e-9


class CubeBeam(Beam):
    """A beam tabulated on HEALPix maps at a set of frequencies.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_tab,)
        Tabulated frequencies in MHz (distinct).
    maps : ndarray, shape (n_tab, 12 nside^2)
        Power maps, topocentric frame, RING order.
    label : str
        Description.
    """

    def __init__(self, freq_mhz: FloatArray, maps: FloatArray, label: str = "beam cube") -> None:
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        cube = np.atleast_2d(np.asarray(maps, dtype=float))
        if cube.shape[0] != freq.size:
            raise InputError(f"beam cube: {cube.shape[0]} maps but {freq.size} frequencies")
        if not hp.isnpixok(cube.shape[1]):
            raise InputError(f"beam cube: {cube.shape[1]} pixels is not a HEALPix map size")
        if not np.all(np.isfinite(freq)) or np.any(freq <= 0):
            raise InputError(f"beam cube: frequencies must be finite and > 0 MHz, got {freq}")
        order = np.argsort(freq)
        freq, cube = freq[order], cube[order]
        if np.any(np.diff(freq) <= 0):
            raise InputError(f"beam cube: repeated frequencies {freq.tolist()}")
        if not np.all(np.isfinite(cube)) or np.any(cube < 0):
            raise InputError("beam cube: power maps must be finite and >= 0 (no UNSEEN pixels)")
        self.freq_mhz = freq
        self.maps = cube
        self.nside = hp.npix2nside(cube.shape[1])
        self.label = f"{label} ({freq.size} maps, {freq[0]:g}-{freq[-1]:g} MHz, nside {self.nside})"

    @classmethod
    def from_fits(cls, path: str | os.PathLike[str]) -> CubeBeam:
        """Read a beam cube in the format described in the module docstring.

        Raises
        ------
        InputError
            Missing file, not HEALPix, or frequencies that are missing or do not match the
            number of maps.
        """
        from eorinfer.sky.io import read_healpix_map

        p = Path(path).expanduser()
        hmap = read_healpix_map(p, fill="error", field="beam.file",
                                default_frame="topocentric")
        freq = _cube_freqs(p, hmap.header, hmap.values.shape[0])
        return cls(freq, hmap.values, label=f"beam cube {p.name}")

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Interpolated power, shape (n_freq, n_dir); see :meth:`Beam.power`.

        Raises
        ------
        InputError
            If a frequency lies outside the tabulated range.
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        vec = np.atleast_2d(np.asarray(n, dtype=float))
        lo, hi = self.freq_mhz[0], self.freq_mhz[-1]
        outside = freq[(freq < lo - FREQ_TOL_MHZ) | (freq > hi + FREQ_TOL_MHZ)]
        if outside.size:
            raise InputError(f"beam cube covers {lo:g}-{hi:g} MHz; requested channel(s) "
                             f"{outside.tolist()} MHz lie outside it (no extrapolation)")
        theta = np.arccos(np.clip(vec[:, 2], -1.0, 1.0))
        phi = np.mod(np.arctan2(vec[:, 1], vec[:, 0]), 2 * np.pi)
        pix, wts = hp.get_interp_weights(self.nside, theta, phi)
        if self.freq_mhz.size == 1:
            j = np.zeros(freq.size, dtype=int)
            frac = np.zeros(freq.size)
        else:
            j = np.clip(np.searchsorted(self.freq_mhz, freq, side="right") - 1, 0,
                        self.freq_mhz.size - 2)
            frac = np.clip((freq - self.freq_mhz[j]) / np.diff(self.freq_mhz)[j], 0.0, 1.0)
        out = np.empty((freq.size, vec.shape[0]))
        for i, (jj, fr) in enumerate(zip(j, frac)):
            lower = np.sum(self.maps[jj][pix] * wts, axis=0)
            if fr > 0:
                upper = np.sum(self.maps[jj + 1][pix] * wts, axis=0)
                lower = (1.0 - fr) * lower + fr * upper
            out[i] = lower
        out[:, vec[:, 2] <= 0] = 0.0
        return out


def _cube_freqs(path: Path, header: dict, n_maps: int) -> FloatArray:
    keys = [f"FREQ{i + 1}" for i in range(n_maps)]
    if all(k in header for k in keys):
        try:
            return np.array([float(header[k]) for k in keys])
        except (TypeError, ValueError) as exc:
            raise InputError(f"beam.file: {str(path)!r} has non-numeric FREQi keywords") from exc
    from astropy.io import fits

    with fits.open(path, memmap=False) as hdul:
        if "FREQS" in hdul and "FREQ_MHZ" in hdul["FREQS"].columns.names:
            freq = np.asarray(hdul["FREQS"].data["FREQ_MHZ"], dtype=float).ravel()
            if freq.size != n_maps:
                raise InputError(f"beam.file: {str(path)!r} lists {freq.size} frequencies in "
                                 f"FREQS.FREQ_MHZ for {n_maps} maps")
            return freq
    raise InputError(f"beam.file: {str(path)!r} gives no frequencies: add header keywords "
                     f"FREQ1..FREQ{n_maps} (MHz) or a FREQS extension with a FREQ_MHZ column")


def write_beam_cube(path: str | os.PathLike[str], freq_mhz: FloatArray, maps: FloatArray, *,
                    nest: bool = False) -> Path:
    """Write a beam cube FITS file (atomically) that :meth:`CubeBeam.from_fits` reads.

    Parameters
    ----------
    path : path
        Destination ``.fits``.
    freq_mhz : ndarray, shape (n_tab,)
        Frequencies in MHz.
    maps : ndarray, shape (n_tab, 12 nside^2)
        Power maps, topocentric frame, in RING (or NESTED with ``nest=True``) order.
    nest : bool
        Ordering of ``maps``.

    Returns
    -------
    pathlib.Path
    """
    from eorinfer.utils.io import atomic_write_with

    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    cube = np.atleast_2d(np.asarray(maps, dtype=float))
    extra = [(f"FREQ{i + 1}", float(f), "MHz, frequency of column") for i, f in enumerate(freq)]
    extra.append(("BEAMFRM", "TOPO", "theta = zenith angle, phi = azimuth E->N"))
    names = [f"P_{i + 1}" for i in range(freq.size)]
    return atomic_write_with(path, lambda tmp: hp.write_map(
        str(tmp), list(cube), nest=nest, column_names=names, extra_header=extra,
        overwrite=True, dtype=np.float64))
