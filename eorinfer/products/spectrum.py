"""The simulated spectrum product: a noiseless drift-scan spectrum and its netCDF format.

:func:`write_spectrum` stores a :class:`SimulatedSpectrum` as netCDF with the package version
and configuration hash; :func:`read_spectrum` reads it back. The simulator that makes one is
:func:`eorinfer.pipeline.assemble_simulate.simulate`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import InputError
from eorinfer.utils.io import load_netcdf, write_netcdf
from eorinfer.utils.provenance import config_hash, provenance

FORMAT_VERSION = 1


@dataclass(frozen=True)
class SimulatedSpectrum:
    """A simulated drift-scan spectrum.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Channel centres in MHz.
    t_ant_k : ndarray, shape (n_freq,)
        24 h average antenna temperature in K.
    lst_hours : ndarray, shape (n_lst,) or None
        LST bin centres in hours (None when only the 24 h average was asked for).
    t_lst_k : ndarray, shape (n_lst, n_freq) or None
        Antenna temperature at each LST bin centre in K.
    sky_label, beam_label : str
        Descriptions of the sky and the beam.
    is_approximation : bool
        True when the sky is the built-in analytic approximation.
    latitude_deg : float
        Site latitude in deg.
    meta : dict
        Extra information (eorinfer version, config hash when read from a file).
    """

    freq_mhz: FloatArray
    t_ant_k: FloatArray
    lst_hours: FloatArray | None = None
    t_lst_k: FloatArray | None = None
    sky_label: str = ""
    beam_label: str = ""
    is_approximation: bool = False
    latitude_deg: float = 0.0
    meta: dict[str, Any] | None = None


def write_spectrum(spec: SimulatedSpectrum, path: str | os.PathLike[str],
                   config: Mapping[str, Any] | None = None) -> Path:
    """Write a spectrum as netCDF (h5netcdf), atomically.

    Variables: ``t_ant_k`` (freq) and, when present, ``t_lst_k`` (lst, freq); coordinates
    ``freq_mhz`` (MHz) and ``lst_hours`` (h). Attributes: ``sky_label``, ``beam_label``,
    ``is_approximation``, ``latitude_deg``, ``eorinfer_version``, ``git_hash``,
    ``format_version``, ``config_hash`` and ``config`` (the resolved configuration as JSON).

    Parameters
    ----------
    spec : SimulatedSpectrum
    path : path
        Destination (``.nc``).
    config : mapping, optional
        The resolved configuration that made it, as plain tables
        (:func:`eorinfer.config.config_to_dict`).

    Returns
    -------
    pathlib.Path
    """
    import xarray as xr

    data: dict[str, Any] = {"t_ant_k": (("freq",), np.asarray(spec.t_ant_k, float))}
    coords: dict[str, Any] = {"freq_mhz": (("freq",), np.asarray(spec.freq_mhz, float))}
    if spec.t_lst_k is not None and spec.lst_hours is not None:
        data["t_lst_k"] = (("lst", "freq"), np.asarray(spec.t_lst_k, float))
        coords["lst_hours"] = (("lst",), np.asarray(spec.lst_hours, float))
    prov = provenance()
    attrs: dict[str, Any] = {
        "title": "eorinfer simulated drift-scan spectrum",
        "sky_label": spec.sky_label, "beam_label": spec.beam_label,
        "is_approximation": int(spec.is_approximation), "latitude_deg": spec.latitude_deg,
        "eorinfer_version": prov["eorinfer_version"], "git_hash": prov["git_hash"],
        "format_version": FORMAT_VERSION, "config_hash": "", "config": "{}",
    }
    if config is not None:
        body = dict(config)
        attrs["config_hash"] = config_hash(body)
        attrs["config"] = json.dumps(body, default=str)
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    ds["freq_mhz"].attrs["units"] = "MHz"
    ds["t_ant_k"].attrs.update(units="K", long_name="24 h average antenna temperature")
    if "t_lst_k" in ds:
        ds["lst_hours"].attrs["units"] = "h"
        ds["t_lst_k"].attrs.update(units="K", long_name="antenna temperature at LST bin centre")
    return write_netcdf(ds, path)


def read_spectrum(path: str | os.PathLike[str]) -> SimulatedSpectrum:
    """Read a spectrum written by :func:`write_spectrum`.

    Raises
    ------
    InputError
        If the file is missing or is not a spectrum file.
    """
    p = Path(path)
    ds = load_netcdf(p, "spectrum file")
    if "t_ant_k" not in ds or "freq_mhz" not in ds.coords:
        raise InputError(f"{str(p)!r} has no t_ant_k / freq_mhz: not an eorinfer spectrum")
    has_lst = "t_lst_k" in ds
    return SimulatedSpectrum(
        freq_mhz=ds["freq_mhz"].values.astype(float),
        t_ant_k=ds["t_ant_k"].values.astype(float),
        lst_hours=ds["lst_hours"].values.astype(float) if has_lst else None,
        t_lst_k=ds["t_lst_k"].values.astype(float) if has_lst else None,
        sky_label=str(ds.attrs.get("sky_label", "")),
        beam_label=str(ds.attrs.get("beam_label", "")),
        is_approximation=bool(ds.attrs.get("is_approximation", 0)),
        latitude_deg=float(ds.attrs.get("latitude_deg", 0.0)),
        meta={k: ds.attrs.get(k) for k in ("eorinfer_version", "git_hash", "format_version",
                                           "config_hash", "config")},
    )
