"""The design product ``design.nc``: weights, layout, kept antennas, eta_max, beam metrics.

Schema (netCDF through xarray, engine h5netcdf):

=================  ================  =======================================================
variable           dims              meaning
=================  ================  =======================================================
freq_mhz           (freq,)           channel centres, MHz
weights            (freq, antenna)   real antenna weights, normalised so that w(0,0) = 1
x_m, y_m           (antenna,)        antenna positions east / north of the array centre, m
p, q               (antenna,)        grid indices -(s-1)/2..(s-1)/2 (grid layouts only)
kept               (antenna,)        True for antennas kept after baseline pruning
eta_max            (freq,)           noise factor of the kept set (Appendix, Eq. eta_max)
objective          (freq,)           value of Eq. fobj per channel
max_dev_db         (freq,)           worst deviation from the target outside the main lobe, dB
sky_efficiency     (freq,)           epsilon = E[S_sky] / (sum w^2 T_ant), exact (optional)
noise_factor       (freq,)           exact sigma[S] sqrt(dnu tau) / E[S_sky] of the kept set's
                                     correlation paradigm, receiver noise included (optional)
noise_factor_dbf   (freq,)           the same for the full DBF array (optional)
t_ant_k            (freq,)           antenna temperature of one element, 24 h mean sky, K
receiver_temp...   (freq,)           receiver_temperature_k used for the noise factors, K
weight_change      (freq,)           |w_c/|w_c| - w_c-1/|w_c-1|| (0 for the first channel)
=================  ================  =======================================================

``eta_max`` is the Appendix's approximation (E[S] ~ sum w^2 T_ant); ``noise_factor`` is the
exact figure (:mod:`eorinfer.design.exact_noise`). Files written before these variables
existed read with them set to None.

Attributes: ``layout``, ``size``, ``spacing_m``, ``optimizer``, ``settings`` (JSON),
``timings`` (JSON), ``eorinfer_version``, ``format_version``, ``config_hash``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import InputError
from eorinfer.utils.io import load_netcdf, write_netcdf
from eorinfer.utils.provenance import provenance

FORMAT_VERSION = 1
OPTIONAL_PER_CHANNEL = ("sky_efficiency", "noise_factor", "noise_factor_dbf", "t_ant_k",
                        "receiver_temperature_k", "weight_change")


@dataclass(frozen=True)
class DesignProduct:
    """Everything downstream needs to know about a designed array.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    weights : ndarray, shape (n_freq, n_ant)
    x_m, y_m : ndarray, shape (n_ant,)
    kept : ndarray of bool, shape (n_ant,)
    eta_max : ndarray, shape (n_freq,)  (NaN where not computed)
    p, q : ndarray of int, shape (n_ant,) or None
    objective, max_dev_db : ndarray, shape (n_freq,) (NaN where not computed)
    sky_efficiency, noise_factor, noise_factor_dbf, t_ant_k, receiver_temperature_k,
    weight_change : ndarray, shape (n_freq,) or None (see the module docstring)
    layout : str
    size : int  (grid size s, 0 for arbitrary layouts)
    spacing_m : float (0 for arbitrary layouts)
    optimizer : str
    settings, timings, meta : dict
    """

    freq_mhz: FloatArray
    weights: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    kept: np.ndarray
    eta_max: FloatArray
    p: np.ndarray | None = None
    q: np.ndarray | None = None
    objective: FloatArray | None = None
    max_dev_db: FloatArray | None = None
    sky_efficiency: FloatArray | None = None
    noise_factor: FloatArray | None = None
    noise_factor_dbf: FloatArray | None = None
    t_ant_k: FloatArray | None = None
    receiver_temperature_k: FloatArray | None = None
    weight_change: FloatArray | None = None
    layout: str = "grid"
    size: int = 0
    spacing_m: float = 0.0
    optimizer: str = ""
    settings: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        nf, na = np.shape(self.weights)
        if np.shape(self.freq_mhz) != (nf,):
            raise InputError(f"design: freq_mhz has shape {np.shape(self.freq_mhz)}, "
                             f"weights has {nf} channels")
        for name in ("x_m", "y_m", "kept"):
            if np.shape(getattr(self, name)) != (na,):
                raise InputError(f"design: {name} has shape {np.shape(getattr(self, name))}, "
                                 f"expected ({na},)")

    @property
    def n_antennas(self) -> int:
        """Number of antennas of the full layout."""
        return int(np.shape(self.weights)[1])

    def replace(self, **changes: Any) -> DesignProduct:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def write_design(product: DesignProduct, path: str | os.PathLike[str],
                 config_hash: str = "") -> Path:
    """Write ``design.nc`` atomically.

    Parameters
    ----------
    product : DesignProduct
    path : path
    config_hash : str
        Hash of the configuration that made it.

    Returns
    -------
    pathlib.Path
    """
    import xarray as xr

    nf = len(product.freq_mhz)
    nan = np.full(nf, np.nan)
    data = {
        "weights": (("freq", "antenna"), np.asarray(product.weights, float)),
        "x_m": (("antenna",), np.asarray(product.x_m, float)),
        "y_m": (("antenna",), np.asarray(product.y_m, float)),
        "kept": (("antenna",), np.asarray(product.kept, bool)),
        "eta_max": (("freq",), np.asarray(product.eta_max, float)),
        "objective": (("freq",), nan if product.objective is None else product.objective),
        "max_dev_db": (("freq",), nan if product.max_dev_db is None else product.max_dev_db),
    }
    for name in OPTIONAL_PER_CHANNEL:
        value = getattr(product, name)
        if value is not None:
            data[name] = (("freq",), np.asarray(value, float))
    if product.p is not None and product.q is not None:
        data["p"] = (("antenna",), np.asarray(product.p, np.int64))
        data["q"] = (("antenna",), np.asarray(product.q, np.int64))
    prov = provenance()
    attrs = {
        "layout": product.layout,
        "size": int(product.size),
        "spacing_m": float(product.spacing_m),
        "optimizer": product.optimizer,
        "settings": json.dumps(product.settings, default=str),
        "timings": json.dumps(product.timings, default=str),
        "meta": json.dumps(product.meta, default=str),
        "eorinfer_version": prov["eorinfer_version"],
        "git_hash": prov["git_hash"],
        "format_version": FORMAT_VERSION,
        "config_hash": config_hash,
    }
    ds = xr.Dataset(data, coords={"freq_mhz": (("freq",), np.asarray(product.freq_mhz, float))},
                    attrs=attrs)
    ds["freq_mhz"].attrs["units"] = "MHz"
    ds["x_m"].attrs["units"] = "m"
    ds["y_m"].attrs["units"] = "m"
    return write_netcdf(ds, path)


def read_design(path: str | os.PathLike[str]) -> DesignProduct:
    """Read a ``design.nc`` written by :func:`write_design`.

    Raises
    ------
    InputError
        If the file is missing or is not a design product.
    """
    p = Path(path)
    ds = load_netcdf(p, "design file")
    missing = [v for v in ("weights", "x_m", "y_m", "kept", "eta_max") if v not in ds]
    if missing:
        raise InputError(f"design file {str(p)!r} lacks variables {missing}: not a design.nc")
    has_pq = "p" in ds and "q" in ds
    return DesignProduct(
        freq_mhz=ds["freq_mhz"].values.astype(float),
        weights=ds["weights"].values.astype(float),
        x_m=ds["x_m"].values.astype(float),
        y_m=ds["y_m"].values.astype(float),
        kept=ds["kept"].values.astype(bool),
        eta_max=ds["eta_max"].values.astype(float),
        p=ds["p"].values.astype(np.int64) if has_pq else None,
        q=ds["q"].values.astype(np.int64) if has_pq else None,
        objective=ds["objective"].values.astype(float),
        max_dev_db=ds["max_dev_db"].values.astype(float),
        **{name: ds[name].values.astype(float) if name in ds else None
           for name in OPTIONAL_PER_CHANNEL},
        layout=str(ds.attrs.get("layout", "")),
        size=int(ds.attrs.get("size", 0)),
        spacing_m=float(ds.attrs.get("spacing_m", 0.0)),
        optimizer=str(ds.attrs.get("optimizer", "")),
        settings=json.loads(ds.attrs.get("settings", "{}")),
        timings=json.loads(ds.attrs.get("timings", "{}")),
        meta={"eorinfer_version": ds.attrs.get("eorinfer_version", ""),
              "format_version": int(ds.attrs.get("format_version", 0)),
              "config_hash": ds.attrs.get("config_hash", ""),
              **json.loads(ds.attrs.get("meta", "{}"))},
    )
