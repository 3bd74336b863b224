"""Configuration -> the regions foreground: index regions, beam-weighted templates, problem.

``foreground.model = "regions"`` (:mod:`eorinfer.foreground.regions`) needs what the
instrument does to each part of the sky, so its templates are made here, at the pipeline layer:

1. the index map (``foreground.regions_index_map``, else the sky's own ``sky.index_map`` or
   uniform ``sky.spectral_index``) is split into N = ``foreground.regions`` regions by the
   quantiles of beta = -alpha (:func:`split_regions`: region r holds the pixels with
   q_r < beta <= q_(r+1), the lowest index in region 1);
2. per region, the base map (``sky.map`` or the analytic sky, less T_CMB when
   ``sky.cmb_handling = "subtract"``) restricted to the region is drift-averaged through the
   configured beam at ``site.latitude_deg`` (:func:`templates_from_sky`): the 24 h ring
   reduction of :mod:`eorinfer.drift.average` with the hour-angle mean beam evaluated once for
   all regions, or, for bin k of an LST-resolved fit, :func:`eorinfer.drift.drift_lst` of the
   same ``observation`` settings as the simulator;
3. the :class:`~eorinfer.foreground.regions.RegionTemplates` are kept in memory (keyed by the
   sections they depend on), so the problems of a comparison or of K LST bins share them.

:func:`regions_problem` is the branch of :func:`eorinfer.pipeline.problem.build_problem` for
this family: a Gaussian likelihood in (21 cm parameters, beta_1..beta_N), the betas sampled,
each with ``[priors.beta_<r>]`` or the default uniform prior
:data:`~eorinfer.foreground.regions.BETA_PRIOR`. With ``foreground.regions_amplitude =
"free"`` each region also has a linear amplitude a_r (``[priors.amp_<r>]``, default normal
:data:`~eorinfer.foreground.regions.AMPLITUDE_PRIOR`), integrated out in closed form
(:class:`eorinfer.inference.marginal_regions.RegionsAmplitudeLikelihood`) when
``likelihood.marginalise_foreground`` is true, else sampled.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.foreground.regions import (
    AMPLITUDE_PRIOR,
    BETA_PRIOR,
    RegionsBasis,
    RegionTemplates,
)

if TYPE_CHECKING:
    from eorinfer.beam.base import Beam
    from eorinfer.config import AnalysisConfig
    from eorinfer.products.observed import ObservedSpectrum
    from eorinfer.sky.model import SkyModel

__all__ = ["region_templates", "regions_basis", "regions_problem", "split_regions",
           "templates_from_sky"]

_CACHE: dict[str, RegionTemplates] = {}
_CACHE_SIZE = 32


def split_regions(index: FloatArray | float, n_regions: int, npix: int,
                  field: str = "foreground.regions") -> tuple[np.ndarray, FloatArray]:
    """Region of every pixel: N quantile intervals of beta = -alpha.

    Parameters
    ----------
    index : ndarray, shape (npix,), or float
        alpha per pixel (T ~ nu^alpha), or one value for the whole sky.
    n_regions : int
        N >= 1.
    npix : int
        Pixels of the map.
    field : str
        Key named by the error.

    Returns
    -------
    labels : ndarray of int, shape (npix,)
        0 .. N - 1; region r holds q_r < beta <= q_(r+1) (region 0 also the minimum).
    edges : ndarray, shape (N + 1,)
        The quantiles q_0 .. q_N of beta.

    Raises
    ------
    ConfigError
        When a region would be empty (more regions than the map's index values can fill).
    """
    beta = -np.broadcast_to(np.asarray(index, dtype=float), (npix,))
    if not np.all(np.isfinite(beta)):
        raise ConfigError("sky.index_map", "non-finite values", "a finite index per pixel")
    edges = np.quantile(beta, np.linspace(0.0, 1.0, n_regions + 1))
    labels = np.searchsorted(edges[1:-1], beta, side="left").astype(np.int64)
    counts = np.bincount(labels, minlength=n_regions)
    if np.any(counts == 0):
        distinct = np.unique(beta).size
        raise ConfigError(field, n_regions, f"a number of regions whose beta quantiles all hold "
                          f"pixels (the index map has {distinct} distinct value(s); region "
                          f"{int(np.argmin(counts)) + 1} would be empty)")
    return labels, edges


def _masked_base(sky: SkyModel, labels: np.ndarray, n_regions: int) -> FloatArray:
    """(T_base - c) restricted to each region, shape (N, npix)."""
    member = labels[None, :] == np.arange(n_regions)[:, None]
    return np.where(member, (sky.t_ref_k - sky.offset_k)[None, :], 0.0)


def templates_from_sky(beam: Beam, sky: SkyModel, labels: np.ndarray, freq_mhz: FloatArray,
                       latitude_deg: float, *, n_lst: int = 0,
                       samples_per_bin: int = 1) -> tuple[FloatArray, FloatArray]:
    """A_r(nu) = sum_{p in r} w_p(nu) (T_base,p - c) of every region, and c sum_p w_p(nu).

    The 24 h average (``n_lst = 0``): with the ring reduction of
    :func:`eorinfer.drift.average.drift_average`, w_p(nu) = Bbar_ring(p)(nu) / sum_r Bbar_r(nu)
    n_r, so A_r = sum_rings Bbar (ring sums of the masked base map) / that denominator; the
    beam is averaged over hour angle once for all regions (one O(n_pix n_freq) reduction).
    ``n_lst = K``: the same through :func:`eorinfer.drift.drift_lst`, once per region.

    Parameters
    ----------
    beam : Beam
    sky : SkyModel
        Base map ``t_ref_k``, ``offset_k`` (c) on the equatorial RING grid.
    labels : ndarray of int, shape (npix,)
        Region of each pixel (:func:`split_regions`).
    freq_mhz : ndarray, shape (n_freq,)
        MHz.
    latitude_deg : float
        Site latitude, deg.
    n_lst : int
        0: the 24 h average; K >= 1: K LST bins.
    samples_per_bin : int
        Instants averaged per LST bin (``observation.lst_samples_per_bin``).

    Returns
    -------
    base : ndarray, shape (N, n_freq), or (K, N, n_freq) for K LST bins
        A_r(nu) in K.
    offset : ndarray, shape (n_freq,)
        c sum_p w_p(nu) in K (= c: the weights sum to one).
    """
    from eorinfer.drift.average import ring_mean_beam
    from eorinfer.drift.checks import check_inputs
    from eorinfer.drift.rings import ring_sums, rings

    n_regions = int(labels.max()) + 1
    masked = _masked_base(sky, labels, n_regions)
    freq, lat = check_inputs(freq_mhz, latitude_deg)
    if n_lst == 0:
        grid = rings(sky.nside)
        bbar = ring_mean_beam(beam, grid, freq, lat)
        den = bbar @ grid.count.astype(float)
        base = (ring_sums(masked, grid) @ bbar.T) / den[None, :]
        return base, sky.offset_k * (bbar @ grid.count.astype(float)) / den
    from eorinfer.drift import drift_lst
    from eorinfer.sky.model import SkyModel as Sky

    per = [drift_lst(beam, Sky(t_ref_k=m, index=0.0, ref_freq_mhz=sky.ref_freq_mhz,
                               offset_k=0.0, nside=sky.nside, label="region"),
                     freq, latitude_deg, n_lst, samples_per_bin=samples_per_bin)[1]
           for m in masked]
    return np.stack(per, axis=1), np.full(freq.shape, float(sky.offset_k))


def _key(cfg: AnalysisConfig, freq: FloatArray, lst: tuple[int, int]) -> str:
    parts = [repr(getattr(cfg, s, None)) for s in ("sky", "beam", "site", "design", "array")]
    parts += [str(cfg.foreground.regions), repr(cfg.foreground.regions_index_map), repr(lst),
              repr(cfg.observation.lst_samples_per_bin), freq.tobytes().hex()]
    return hashlib.sha256("|".join(parts).encode()).hexdigest()


def _index_sky(cfg: AnalysisConfig, sky: SkyModel) -> SkyModel:
    """The sky whose index map defines the regions (``foreground.regions_index_map``)."""
    from eorinfer.sky import make_sky

    name = cfg.foreground.regions_index_map
    if name is None:
        return sky
    try:
        return make_sky(dataclasses.replace(cfg.sky, index_map=name))
    except ConfigError as exc:
        raise ConfigError("foreground.regions_index_map", name, exc.allowed) from exc


def region_templates(cfg: AnalysisConfig, freq_mhz: FloatArray, *, lst_bin: int | None = None,
                     design: Any = None) -> RegionTemplates:
    """The region templates of a configuration on ``freq_mhz`` (cached in memory).

    Parameters
    ----------
    cfg : AnalysisConfig
        ``sky``, ``beam`` (``design.file`` for a station beam), ``site.latitude_deg``,
        ``foreground.regions`` / ``regions_index_map``; for an LST bin also
        ``likelihood.lst_bins`` (K) and ``observation.lst_samples_per_bin``.
    freq_mhz : ndarray, shape (n_freq,)
        The data's channels, MHz.
    lst_bin : int, optional
        Bin k of K LST bins (None: the 24 h average).
    design : DesignProduct, optional
        The design of a station beam (not cached when given).

    Returns
    -------
    RegionTemplates
    """
    from eorinfer.pipeline.assemble_design import make_beam
    from eorinfer.sky import make_sky

    freq = np.asarray(freq_mhz, dtype=float)
    n_lst = 0 if lst_bin is None else max(int(cfg.likelihood.lst_bins), 1)
    key = _key(cfg, freq, (n_lst, -1 if lst_bin is None else int(lst_bin)))
    if design is None and key in _CACHE:
        return _CACHE[key]
    sky = make_sky(cfg.sky)
    n_regions = int(cfg.foreground.regions)
    index_sky = _index_sky(cfg, sky)
    labels, edges = split_regions(index_sky.index, n_regions, sky.npix)
    beam = make_beam(cfg, design)
    base, offset = templates_from_sky(beam, sky, labels, freq, cfg.site.latitude_deg,
                                      n_lst=n_lst,
                                      samples_per_bin=cfg.observation.lst_samples_per_bin)
    if lst_bin is not None:
        base = base[int(lst_bin)]
    beta = -np.broadcast_to(np.asarray(index_sky.index, dtype=float), (sky.npix,))
    counts = np.bincount(labels, minlength=n_regions)
    where = "24 h" if lst_bin is None else f"LST bin {lst_bin} of {n_lst}"
    tpl = RegionTemplates(
        freq_mhz=freq, base_k=base, offset_k=offset, ref_freq_mhz=sky.ref_freq_mhz,
        curvature=sky.curvature, beta_mean=np.bincount(labels, beta, n_regions) / counts,
        beta_edges=edges, pixel_fraction=counts / sky.npix,
        label=f"{n_regions} index region(s) of {index_sky.label}; beam {beam.label}; "
              f"latitude {cfg.site.latitude_deg:g} deg, {where}")
    if design is None:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = tpl
    return tpl


def _lst_bin(cfg: AnalysisConfig, data: ObservedSpectrum) -> int | None:
    """Bin k of a K >= 2 LST-resolved fit (None: the 24 h average, K = 1 included).

    Raises
    ------
    ConfigError
        When the bin's centre is not the simulator's (k + 1/2) 24 h / K.
    """
    from eorinfer.drift.lst import lst_bin_centres

    k = data.meta.get("lst_bin")
    n_bins = int(cfg.likelihood.lst_bins)
    if k is None or n_bins < 2:
        return None
    want = float(lst_bin_centres(n_bins)[int(k)])
    got = data.meta.get("lst_hours", want)
    if abs(float(got) - want) > 1e-6:
        raise ConfigError("foreground.model", "regions", f"LST bins centred at (k + 1/2) 24 h / "
                          f"K (bin {k} of {n_bins}: {want:g} h; the data's: {float(got):g} h)")
    return int(k)


def regions_basis(cfg: AnalysisConfig, freq_mhz: FloatArray) -> RegionsBasis:
    """The 24 h :class:`RegionsBasis` of a configuration (mock data's truth: best-fit betas)."""
    return RegionsBasis(region_templates(cfg, freq_mhz))


def regions_problem(cfg: AnalysisConfig, data: ObservedSpectrum, signal: Any,
                    signal_priors: dict[str, Any]) -> dict[str, Any]:
    """:func:`~eorinfer.pipeline.problem.build_problem` of ``foreground.model = "regions"``.

    theta = (21 cm parameters, beta_1..beta_N); a Gaussian likelihood with the noise of the
    other families (``noise.sigma_k``, a measured file's sigma, or T Delta_rel with
    ``noise.temperature``). A bin of an LST-resolved fit (``data.meta["lst_bin"]``) gets
    that bin's templates. With ``foreground.regions_amplitude = "free"`` the model has the
    amplitudes a_1..a_N too (``[priors.amp_<r>]``, default normal
    :data:`~eorinfer.foreground.regions.AMPLITUDE_PRIOR`): integrated out analytically when
    ``likelihood.marginalise_foreground`` (the problem is then marginalised, its
    ``fg_priors`` the amplitudes' priors), else sampled before the indices.

    Parameters
    ----------
    cfg : AnalysisConfig
    data : ObservedSpectrum
    signal : SignalModel or None
        The configured 21 cm model.
    signal_priors : dict of str -> Prior
        Its priors (:func:`eorinfer.pipeline.problem.signal_priors`).

    Returns
    -------
    dict
        The keyword arguments of :class:`eorinfer.pipeline.problem.Problem`.

    Raises
    ------
    ConfigError
        For ``noise.model = "fit"``, a prior on an unknown parameter, too many regions, free
        amplitudes in an LST-resolved fit, or marginalised amplitudes with
        ``noise.temperature = "model"``.
    """
    from eorinfer.inference.model import SkyModel
    from eorinfer.inference.priors import PriorSet

    if cfg.noise.model == "fit":
        raise ConfigError("foreground.model", "regions", "a family other than 'regions' with "
                          "noise.model = 'fit' (the regions likelihood takes a fixed sigma)")
    free = cfg.foreground.regions_amplitude == "free"
    lst_bin = _lst_bin(cfg, data)
    if free and lst_bin is not None:
        raise ConfigError("foreground.regions_amplitude", "free", "'fixed' with "
                          "likelihood.lst_bins >= 2 (free amplitudes per LST bin are not "
                          "supported)")
    fg = RegionsBasis(region_templates(cfg, data.freq_mhz, lst_bin=lst_bin),
                      free_amplitude=free)
    sky = SkyModel(data.freq_mhz, fg, signal)
    unknown = [k for k in cfg.priors if k not in set(sky.param_names) | {"foreground"}]
    if unknown:
        raise ConfigError(f"priors.{unknown[0]}", "", "a parameter of the model: "
                          f"{', '.join(sky.param_names)}")
    fg_pri = [_region_prior(cfg, n) for n in fg.param_names]
    like = _gaussian(cfg, data, sky)
    allp: dict[str, Any] = {**signal_priors, **dict(zip(fg.param_names, fg_pri, strict=True))}
    resolved = PriorSet(sky.param_names, allp).describe()
    if free and cfg.likelihood.marginalise_foreground:
        from eorinfer.inference.marginal_regions import RegionsAmplitudeLikelihood

        if like.temperature == "model":
            raise ConfigError("noise.temperature", "model", "'data' (or noise.sigma_k) when "
                              "the regions' free amplitudes are marginalised (sigma must not "
                              "depend on them)")
        n = fg.n_regions
        marg = RegionsAmplitudeLikelihood(data.t_k, sky, like.sigma_k, fg_pri[:n])
        sampled = {k: v for k, v in allp.items() if k in marg.param_names}
        return {"likelihood": marg, "priors": PriorSet(marg.param_names, sampled),
                "sky_model": sky, "data": data, "marginalised": True,
                "fg_priors": tuple(fg_pri[:n]), "resolved_priors": resolved}
    return {"likelihood": like, "priors": PriorSet(sky.param_names, allp), "sky_model": sky,
            "data": data, "marginalised": False, "fg_priors": tuple(fg_pri),
            "resolved_priors": resolved}


def _region_prior(cfg: AnalysisConfig, name: str) -> Any:
    """``[priors.<name>]`` of an index or amplitude, else its default (uniform / normal)."""
    from eorinfer.inference.priors import Normal, Uniform, prior_from_spec

    if name in cfg.priors:
        return prior_from_spec(cfg.priors[name], f"priors.{name}")
    return Normal(*AMPLITUDE_PRIOR) if name.startswith("amp_") else Uniform(*BETA_PRIOR)


def _gaussian(cfg: AnalysisConfig, data: ObservedSpectrum, sky: Any) -> Any:
    """The Gaussian likelihood of the sky model with the configured (or the file's) noise."""
    from eorinfer.inference.likelihood import GaussianLikelihood
    from eorinfer.inference.measured import weights_of

    if data.meta.get("measured") and data.meta.get("noise_model") == "given":
        return GaussianLikelihood(data.freq_mhz, data.t_k, sky,
                                  sigma_k=np.asarray(data.sigma_k, float))
    if cfg.noise.sigma_k is not None:
        return GaussianLikelihood(data.freq_mhz, data.t_k, sky,
                                  sigma_k=np.full(data.t_k.shape, float(cfg.noise.sigma_k))
                                  / np.sqrt(weights_of(data)))
    return GaussianLikelihood(data.freq_mhz, data.t_k, sky, rel_noise=data.rel_noise,
                              temperature=cfg.noise.temperature)
