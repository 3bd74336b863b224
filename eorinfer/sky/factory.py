"""Build the :class:`~eorinfer.sky.model.SkyModel` a configuration asks for."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eorinfer.config.simulate import SkyConfig
from eorinfer.errors import InputError
from eorinfer.sky.analytic import LABEL as ANALYTIC_LABEL
from eorinfer.sky.analytic import analytic_sky_408
from eorinfer.sky.index_map import LABELS, constructed_index, construction_name
from eorinfer.sky.io import read_healpix_map, regrid
from eorinfer.sky.model import SkyModel
from eorinfer.sky.rotate import to_equatorial


def make_sky(cfg: SkyConfig) -> SkyModel:
    """The sky model of a ``[sky]`` section, on the equatorial RING grid at ``cfg.nside``.

    Parameters
    ----------
    cfg : SkyConfig
        ``map`` (HEALPix FITS at ``ref_freq_mhz``, K; unset: the analytic sky),
        ``spectral_index`` or ``index_map`` (a FITS map or a construction of
        :mod:`eorinfer.sky.index_map`), ``index_curvature``, ``cmb_handling``, ``t_cmb_k``,
        ``map_zero_level_k``, ``frame``, ``ordering``, ``fill``, ``nside``.

    Returns
    -------
    SkyModel

    Raises
    ------
    ConfigError
        For an ``index_map`` that is neither a construction name nor an existing file.
    InputError
        For a missing or malformed map, or one with UNSEEN pixels and ``fill = "error"``.
    """
    if cfg.map is None:
        t_gal = analytic_sky_408(cfg.nside)[None, :]
        frame, label, approx, ref = "galactic", ANALYTIC_LABEL, True, 408.0
    else:
        hmap = read_healpix_map(cfg.map, ordering=cfg.ordering, frame=cfg.frame,
                                fill=cfg.fill, field="sky.map")
        t_gal = regrid(hmap.values[:1], cfg.nside)
        frame, approx, ref = hmap.frame, False, cfg.ref_freq_mhz
        label = f"{Path(cfg.map).name} ({frame}, nside {hmap.nside})"
    t_ref = to_equatorial(t_gal, frame)[0] + cfg.map_zero_level_k
    offset = cfg.t_cmb_k if cfg.cmb_handling == "subtract" else 0.0
    index, index_label = _index(cfg, t_ref, ref)
    label += index_label
    if cfg.cmb_handling == "subtract" and np.any(t_ref <= offset):
        raise InputError(f"sky: {int(np.sum(t_ref <= offset))} pixel(s) are at or below "
                         f"T_CMB = {offset} K, so (T - T_CMB) cannot be scaled as a power law; "
                         "set sky.cmb_handling = 'include' or sky.map_zero_level_k")
    return SkyModel(t_ref_k=t_ref, index=index, ref_freq_mhz=ref, offset_k=offset,
                    nside=cfg.nside, label=label, is_approximation=approx,
                    curvature=float(cfg.index_curvature))


def _index(cfg: SkyConfig, t_ref: np.ndarray, ref: float) -> tuple[np.ndarray | float, str]:
    """alpha (uniform, a construction or a file map) and its label suffix."""
    if cfg.index_map is None:
        index: np.ndarray | float = float(cfg.spectral_index)
        label = f", alpha = {cfg.spectral_index:g}"
    elif (name := construction_name(cfg.index_map)) is not None:
        index = constructed_index(name, t_ref, cfg.nside, ref)
        label = f", {LABELS[name]}"
    else:
        imap = read_healpix_map(cfg.index_map, ordering=cfg.ordering, frame=cfg.frame,
                                fill=cfg.fill, field="sky.index_map")
        index = to_equatorial(regrid(imap.values[:1], cfg.nside), imap.frame)[0]
        label = f", index map {Path(cfg.index_map).name}"
    if cfg.index_curvature != 0.0:
        label += f", curvature {cfg.index_curvature:g}"
    return index, label
