"""Collapsed fraction of haloes above the atomic-cooling mass (SIGNAL_MODEL.md section 4).

The package's replacement for the ``hmf`` + CAMB table ARES downloads:

* the z = 0 linear matter transfer function T(k) from CAMB (``source="camb"``, the default
  when a CAMB table is shipped or cached or camb is installed; see
  :mod:`eorinfer.signal.camb_backend`), or the Eisenstein & Hu (1998) fit with baryon wiggles
  (``source="builtin"``, the no-CAMB fallback: sigma(M) 0.5-1.2 % high for 1e8-1e6 M_sun, so
  f_coll 9-20 % high at z = 20-30, docs/physical_model.md); P(k) ~ k^ns T^2(k), normalised to
  sigma8; top-hat sigma(M) with M = 4 pi rho_m0 R^3 / 3;
* linear growth D(a) ~ E(a) int_0^a da' / [a' E(a')]^3 with radiation in E(a), D(1) = 1
  (what ``hmf``, hence ARES, uses), or CAMB's own growth (recipe ``"camb-growth"``, the
  ``consistent`` convention's: 1.5 % higher at z = 20 and 2.3 % at z = 30;
  docs/physical_model.md); recipe ``"ares"`` is ARES's table recipe
  (:mod:`eorinfer.signal.ares_hmf`);
* Press-Schechter or Sheth-Tormen collapsed fraction in closed form at
  nu_min = delta_c / [sigma(M_min) D(z)];
* M_min(T_min, z) of Barkana & Loeb (2001, eq. 26) with mu = 0.61 and Bryan-Norman Delta_c.

:func:`hmf_tables` builds the cosmology-dependent pieces once (sigma(M) and D(z) splines,
about 0.4 s with Eisenstein-Hu, 20-60 s with the CAMB run), keeps them in memory per
(cosmology, model) and on disk per cosmology (an ``.npz`` in ``<cache_root>/signal``, see
:func:`eorinfer.utils.cache.cached_arrays`; a few milliseconds to load);
:meth:`HMFTables.fcoll` and :meth:`HMFTables.dfcoll_dz` are then vectorised closed-form
evaluations (tens of microseconds for a few hundred redshifts), so a sampler can vary T_min
freely. Only :func:`fcoll_of_nu` imports scipy (``scipy.special``,
lazily): the splines are numpy :class:`~eorinfer.signal.spline.PiecewiseCubic` objects, so
``dfcoll_dz`` from cached tables runs without scipy.

References
----------
Eisenstein D. J., Hu W., 1998, ApJ 496, 605. Sheth R. K., Tormen G., 1999, MNRAS 308, 119.
Press W. H., Schechter P., 1974, ApJ 187, 425. Barkana R., Loeb A., 2001, Phys. Rep. 349, 125.
Bryan G. L., Norman M. L., 1998, ApJ 495, 80.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer._version import __version__
from eorinfer.errors import ConfigError
from eorinfer.signal import ares_hmf, camb_backend
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY, Cosmology
from eorinfer.signal.eh98 import eh98_transfer
from eorinfer.signal.spline import PiecewiseCubic
from eorinfer.utils.cache import cache_key, cached_arrays

DELTA_C = 1.686
ST_A, ST_a, ST_p = 0.3222, 0.707, 0.3
DFDZ_WEIGHTS = {"total": 1.0, "fixed_mass": 0.0, "ares": 2.0}
"""Weight of the M_min boundary term in :meth:`HMFTables.dfcoll_dz` for each ``kind``."""
HMF_MODELS = ("ST", "PS")
HMF_RECIPES = ("full", "ares", "camb-growth")
"""Recipes of the CAMB tables: ``full`` (CAMB's transfer function to 500 Mpc^-1, the growth
integral), ``ares`` (ARES's tables, :mod:`eorinfer.signal.ares_hmf`), ``camb-growth`` (the
full transfer function and CAMB's own growth factor)."""
MU_ARES = 0.61

TABLE_VERSION = 1
"""Version of the tables' recipe and layout: bump it when the builder changes, so that
stale files in the disk cache are not used."""
CAMB_TABLE_VERSION = 1
"""As :data:`TABLE_VERSION`, for the tables built from CAMB's transfer function."""
LNM_GRID = (math.log(1e0), math.log(1e18), 541)  # ln(M / M_sun) knots of ln sigma
LNK_GRID = (math.log(1e-6), math.log(1e6), 8001)  # ln(k Mpc) quadrature nodes of sigma^2
LNA_GRID = (math.log(1e-7), 0.0, 40001)  # ln a nodes of the growth integral
ZP1_MAX = 2001.0  # the growth spline covers 1 + z < ZP1_MAX


# --- linear power spectrum -------------------------------------------------------------------
def _tophat(x: FloatArray) -> FloatArray:
    small = x < 1e-3
    xs = np.where(small, 1.0, x)
    w = 3.0 * (np.sin(xs) - xs * np.cos(xs)) / xs**3
    return np.where(small, 1.0 - x * x / 10.0, w)


def transfer_function(cosmo: Cosmology, source: str = "builtin",
                      recipe: str = "full") -> tuple[FloatArray, FloatArray]:
    """The matter transfer function on the quadrature nodes of sigma(M).

    Parameters
    ----------
    cosmo : Cosmology
    source : {"camb", "builtin"}
        CAMB's z = 0 total-matter transfer function (evolved to
        :data:`~eorinfer.signal.camb_backend.K_MAX_CAMB`, continued with the Eisenstein-Hu
        shape beyond), or :func:`eh98_transfer`.
    recipe : {"full", "ares"}
        With ``source="camb"``: ``"ares"`` is ARES's table recipe
        (:func:`eorinfer.signal.ares_hmf.transfer`).

    Returns
    -------
    lnk : ndarray, shape (LNK_GRID[2],)
        ln(k Mpc).
    T : ndarray, shape (LNK_GRID[2],)
    """
    lnk = np.linspace(*LNK_GRID)
    k = np.exp(lnk)
    if source == "camb" and recipe == "ares":
        return lnk, ares_hmf.transfer(cosmo, k)
    if source == "camb":
        k_c, t_c = camb_backend.matter_transfer(camb_backend.linear_results(cosmo), cosmo)
        return lnk, camb_backend.transfer_on(k, k_c, t_c, lambda q: eh98_transfer(q, cosmo))
    return lnk, eh98_transfer(k, cosmo)


def _sigma_unnormalised(radius_mpc: FloatArray, cosmo: Cosmology,
                        transfer: tuple[FloatArray, FloatArray]) -> FloatArray:
    lnk, tk = transfer
    k = np.exp(lnk)
    pk = k**cosmo.ns * tk**2
    w = _tophat(np.outer(radius_mpc, k))
    integrand = k**3 * pk * w * w / (2.0 * math.pi**2)
    return np.sqrt(np.trapezoid(integrand, lnk, axis=-1))


# --- growth ------------------------------------------------------------------------------------
def _growth_spline(cosmo: Cosmology, recipe: str = "full") -> PiecewiseCubic:
    """ln D against ln(1 + z), D(0) = 1.

    ``recipe``: ``"full"`` the integral with the package's E(z), ``"ares"`` with the E(z) of
    ``hmf``'s cosmology, ``"camb-growth"`` CAMB's growth (:func:`camb_backend.camb_growth`).
    """
    if recipe == "camb-growth":
        zp1, d = camb_backend.camb_growth(cosmo)
        return PiecewiseCubic.not_a_knot(np.log(zp1), np.log(d))
    lna = np.linspace(*LNA_GRID)
    a = np.exp(lna)
    efunc = (lambda z: ares_hmf.efunc(cosmo, z)) if recipe == "ares" else cosmo.efunc_rad
    e = efunc(1.0 / a - 1.0)
    integrand = 1.0 / (a * a * e**3)  # d lna / (a^2 E^3) = da / (a E)^3
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1])
                                           * np.diff(lna))])
    # the integral from 0 to a_min (radiation era, integrand ~ a^4 / Or^1.5) is negligible
    d = e * cum
    d /= d[-1]
    zp1 = 1.0 / a[::-1]
    keep = zp1 < ZP1_MAX
    return PiecewiseCubic.not_a_knot(np.log(zp1[keep]), np.log(d[::-1][keep]))


# --- minimum mass ----------------------------------------------------------------------------
def delta_vir(z: FloatArray | float, cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Bryan & Norman (1998) overdensity Delta_c = 18 pi^2 + 82 d - 39 d^2, d = Om(z) - 1."""
    d = cosmo.omega_m_z(z) - 1.0
    return 18.0 * math.pi**2 + 82.0 * d - 39.0 * d * d


def m_min(t_min: FloatArray | float, z: FloatArray | float,
          cosmo: Cosmology = DEFAULT_COSMOLOGY, mu: float = MU_ARES) -> FloatArray:
    """Minimum halo mass for virial temperature ``t_min``, M_sun (Barkana & Loeb 2001 eq. 26).

    Parameters
    ----------
    t_min : float or ndarray
        Minimum virial temperature, K.
    z : float or ndarray
        Redshift (broadcast against ``t_min``).
    cosmo : Cosmology
    mu : float
        Mean molecular weight (ARES: 0.61).

    Returns
    -------
    ndarray
        M_min in M_sun (not M_sun/h).
    """
    z = np.asarray(z, dtype=float)
    omz = cosmo.omega_m_z(z)
    geo = cosmo.omega_m * delta_vir(z, cosmo) / (omz * 18.0 * math.pi**2)
    return (1.0e8 / cosmo.h * (np.asarray(t_min, dtype=float) / 1.98e4) ** 1.5
            * (mu / 0.6) ** -1.5 * geo**-0.5 * ((1.0 + z) / 10.0) ** -1.5)


# --- multiplicity functions --------------------------------------------------------------------
def fcoll_of_nu(nu: FloatArray, model: str = "ST") -> FloatArray:
    """Collapsed fraction above peak height ``nu`` (closed form)."""
    from scipy.special import erfc, gamma, gammaincc  # lazy: not needed by dfcoll_dz

    nu = np.asarray(nu, dtype=float)
    if model == "PS":
        return erfc(nu / math.sqrt(2.0))
    x = 0.5 * ST_a * nu * nu
    return ST_A * (erfc(np.sqrt(x)) + 2.0**-ST_p / math.sqrt(math.pi)
                   * gamma(0.5 - ST_p) * gammaincc(0.5 - ST_p, x))


def multiplicity(nu: FloatArray, model: str = "ST") -> FloatArray:
    """f(nu) = -d f_coll / d nu (> 0)."""
    nu = np.asarray(nu, dtype=float)
    if model == "PS":
        return math.sqrt(2.0 / math.pi) * np.exp(-0.5 * nu * nu)
    anu2 = ST_a * nu * nu
    return (ST_A * math.sqrt(2.0 * ST_a / math.pi) * (1.0 + anu2**-ST_p)
            * np.exp(-0.5 * anu2))


@dataclass(frozen=True)
class HMFTables:
    """Cosmology-dependent splines for fast f_coll evaluations.

    Attributes
    ----------
    cosmo : Cosmology
    model : str
        ``"ST"`` (Sheth-Tormen) or ``"PS"`` (Press-Schechter).
    """

    cosmo: Cosmology
    model: str
    _lnsigma: PiecewiseCubic  # ln sigma against ln(M / M_sun)
    _lngrowth: PiecewiseCubic  # ln D against ln(1 + z)
    _zcache: dict = field(default_factory=dict, compare=False, hash=False, repr=False)
    source: str = "builtin"  # where the transfer function came from: "camb" or "builtin"
    recipe: str = "full"  # one of HMF_RECIPES ("full" whenever the source is "builtin")

    def sigma(self, mass_msun: FloatArray | float) -> FloatArray:
        """rms linear fluctuation today in top-hat spheres of mass ``mass_msun`` [M_sun]."""
        return np.exp(self._lnsigma(np.log(mass_msun)))

    def growth(self, z: FloatArray | float) -> FloatArray:
        """Linear growth factor D(z), D(0) = 1 (radiation included)."""
        return np.exp(self._lngrowth(np.log1p(z)))

    def _zfactors(self, z: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """ln M_min(T=1 K, z), d ln M_min / dz, ln D(z), d ln D / dz (cached per z array)."""
        key = (z.shape, z.tobytes())
        hit = self._zcache.get(key)
        if hit is not None:
            return hit
        lnzp1 = np.log1p(z)
        lnm1 = np.log(m_min(1.0, z, self.cosmo))
        dz = 1e-4 * (1.0 + z)
        dlnm_dz = (np.log(m_min(1.0, z + dz, self.cosmo))
                   - np.log(m_min(1.0, z - dz, self.cosmo))) / (2.0 * dz)
        out = (lnm1, dlnm_dz, self._lngrowth(lnzp1), self._lngrowth(lnzp1, 1) / (1.0 + z))
        if len(self._zcache) > 32:
            self._zcache.clear()
        self._zcache[key] = out
        return out

    def nu_min(self, z: FloatArray, t_min: FloatArray | float) -> FloatArray:
        """Peak height delta_c / [sigma(M_min) D(z)] of the minimum mass."""
        lnm1, _, lnd, _ = self._zfactors(np.asarray(z, dtype=float))
        lnm = lnm1 + 1.5 * np.log(t_min)
        return DELTA_C / np.exp(self._lnsigma(lnm) + lnd)

    def fcoll(self, z: FloatArray | float, t_min: FloatArray | float) -> FloatArray:
        """Collapsed fraction in haloes above M_min(t_min, z).

        Parameters
        ----------
        z : float or ndarray
            Redshift.
        t_min : float or ndarray
            Minimum virial temperature, K (broadcast against ``z``).

        Returns
        -------
        ndarray
        """
        return fcoll_of_nu(self.nu_min(np.asarray(z, float), t_min), self.model)

    def dfcoll_dz(self, z: FloatArray | float, t_min: FloatArray | float,
                  kind: str = "total") -> FloatArray:
        """Redshift derivative of f_coll(z, M_min(z)) (negative).

        Parameters
        ----------
        z : float or ndarray
        t_min : float or ndarray
            Minimum virial temperature, K (broadcast against ``z``).
        kind : str
            ``"total"``: d f_coll[z, M_min(z)] / dz; ``"fixed_mass"``: the partial derivative
            at fixed M_min; ``"ares"``: ARES's rate, the total derivative minus once more the
            boundary term M_min dn/dM dM_min/dz / rho_m (SIGNAL_MODEL.md 4.3), i.e.
            fixed-mass partial + 2 x (df/dM)(dM/dz), about 0.87 x the total.

        Returns
        -------
        ndarray
        """
        weight = DFDZ_WEIGHTS.get(kind)
        if weight is None:
            raise ConfigError("kind", kind, "one of total, fixed_mass, ares")
        lnm1, dlnm_dz, lnd, dlnd_dz = self._zfactors(np.asarray(z, dtype=float))
        lnm = lnm1 + 1.5 * np.log(t_min)
        lnsig, dlnsig_dlnm = self._lnsigma.with_derivative(lnm)
        nu = DELTA_C / np.exp(lnsig + lnd)
        # d nu / dz = nu [-dlnD/dz - (dln sigma / dln M)(dln M_min / dz) x weight]
        dnu_dz = nu * (-dlnd_dz - weight * dlnsig_dlnm * dlnm_dz)
        return -multiplicity(nu, self.model) * dnu_dz


_SPLINE_NAMES = ("lnsigma_x", "lnsigma_c", "lngrowth_x", "lngrowth_c")


def _build_arrays(cosmo: Cosmology, source: str = "builtin",
                  recipe: str = "full") -> dict[str, FloatArray]:
    """Knots and coefficients of the ln sigma(ln M) and ln D(ln(1+z)) splines.

    ~0.4 s with the built-in transfer function; with ``source="camb"`` the CAMB run to
    k = 500 Mpc^-1 dominates (5-30 s). ``recipe="ares"`` (with ``"camb"``): ARES's tables
    (:mod:`eorinfer.signal.ares_hmf`, a few seconds).
    """
    transfer = transfer_function(cosmo, source, recipe)
    lnm = np.linspace(*LNM_GRID)
    radius = (3.0 * np.exp(lnm) / (4.0 * math.pi * cosmo.rho_m0_msun_mpc3)) ** (1.0 / 3.0)
    sig = _sigma_unnormalised(radius, cosmo, transfer)
    r8 = 8.0 / cosmo.h
    norm = cosmo.sigma8 / _sigma_unnormalised(np.array([r8]), cosmo, transfer)[0]
    lnsigma = PiecewiseCubic.not_a_knot(lnm, np.log(sig * norm))
    lngrowth = _growth_spline(cosmo, recipe if source == "camb" else "full")
    return {"lnsigma_x": lnsigma.x, "lnsigma_c": lnsigma.c,
            "lngrowth_x": lngrowth.x, "lngrowth_c": lngrowth.c}


def _valid_arrays(arrays: dict[str, FloatArray]) -> bool:
    """Shapes and finiteness of loaded spline arrays (a damaged cache file fails)."""
    for name in ("lnsigma", "lngrowth"):
        x, c = arrays[f"{name}_x"], arrays[f"{name}_c"]
        if (x.ndim != 1 or x.size < 4 or c.shape != (4, x.size - 1)
                or not (np.all(np.isfinite(x)) and np.all(np.isfinite(c)))
                or not np.all(np.diff(x) > 0)):
            return False
    return arrays["lnsigma_x"].size == LNM_GRID[2]


def tables_cache_key(cosmo: Cosmology, source: str = "camb", recipe: str = "full") -> str:
    """Disk-cache key of the HMF tables: cosmology, grids, recipe version, package version.

    Parameters
    ----------
    cosmo : Cosmology
    source : {"camb", "builtin"}
        The transfer function's source (the two recipes have different keys).
    recipe : {"full", "ares", "camb-growth"}
        With ``"camb"``: the recipe (:data:`HMF_RECIPES`; different keys).
    """
    if source == "camb" and recipe == "camb-growth":
        return "hmf-" + cache_key("hmf-camb-growth", CAMB_TABLE_VERSION, __version__,
                                  dataclasses.astuple(cosmo), LNM_GRID, LNK_GRID, DELTA_C,
                                  camb_backend.K_MAX_CAMB, camb_backend.GROWTH_RADIUS_MPC,
                                  camb_backend.GROWTH_ZP1_MAX, camb_backend.GROWTH_N_Z)
    if source == "camb" and recipe == "ares":
        return "hmf-" + cache_key("hmf-camb-ares", CAMB_TABLE_VERSION, __version__,
                                  dataclasses.astuple(cosmo), LNM_GRID, LNK_GRID, LNA_GRID,
                                  ZP1_MAX, DELTA_C, ares_hmf.ARES_CAMB_KMAX,
                                  ares_hmf.HMF_M_NU_EV, ares_hmf.HMF_N_EFF, ares_hmf.HMF_T_CMB)
    if source == "camb":
        return "hmf-" + cache_key("hmf-camb", CAMB_TABLE_VERSION, __version__,
                                  dataclasses.astuple(cosmo), LNM_GRID, LNK_GRID, LNA_GRID,
                                  ZP1_MAX, DELTA_C, camb_backend.K_MAX_CAMB)
    return "hmf-" + cache_key("hmf", TABLE_VERSION, __version__, dataclasses.astuple(cosmo),
                              LNM_GRID, LNK_GRID, LNA_GRID, ZP1_MAX, DELTA_C)


FALLBACK_ACCURACY = "Eisenstein-Hu transfer function: f_coll 9-20 % high at z = 20-30"


@lru_cache(maxsize=32)
def hmf_tables(cosmo: Cosmology = DEFAULT_COSMOLOGY, model: str = "ST",
               use_cache: bool = True, source: str = "auto", recipe: str = "full") -> HMFTables:
    """Build (once per cosmology and model) the sigma(M) and growth splines.

    Parameters
    ----------
    cosmo : Cosmology
    model : str
        ``"ST"`` or ``"PS"``.
    use_cache : bool
        Read / write the splines in the disk cache (``<cache_root>/signal``; also off when
        ``$EORINFER_NO_CACHE`` is set) and the shipped tables. The cached splines equal freshly
        built ones bit for bit.
    source : {"auto", "camb", "builtin"}
        The transfer function: ``"camb"`` (a cached or shipped CAMB table, else built with
        camb; :class:`~eorinfer.signal.camb_backend.CambMissingError` if camb is missing),
        ``"builtin"`` (Eisenstein-Hu) or ``"auto"`` (``"camb"``, falling back to
        ``"builtin"`` with a :class:`~eorinfer.signal.camb_backend.CambFallbackWarning` when
        camb is needed and missing).
    recipe : {"full", "ares", "camb-growth"}
        When the source is CAMB: ``"ares"`` is ARES's table recipe
        (:mod:`eorinfer.signal.ares_hmf`), ``"camb-growth"`` takes D(z) from CAMB (see
        :data:`HMF_RECIPES`); the built-in fallback is the same for all.

    Returns
    -------
    HMFTables
        ``.source`` says which transfer function was used, ``.recipe`` which recipe.
    """
    if model not in HMF_MODELS:
        raise ConfigError("hmf_model", model, "one of " + ", ".join(HMF_MODELS))
    if recipe not in HMF_RECIPES:
        raise ConfigError("hmf_recipe", recipe, "one of " + ", ".join(HMF_RECIPES))

    def load(src: str) -> dict[str, FloatArray]:
        return cached_arrays("signal", tables_cache_key(cosmo, src, recipe), _SPLINE_NAMES,
                             lambda: _build_arrays(cosmo, src, recipe), check=_valid_arrays,
                             use_cache=use_cache)

    used, arrays = camb_backend.load_with_fallback("the halo mass function", FALLBACK_ACCURACY,
                                                   source, load)
    return HMFTables(cosmo=cosmo, model=model,
                     _lnsigma=PiecewiseCubic(arrays["lnsigma_x"], arrays["lnsigma_c"]),
                     _lngrowth=PiecewiseCubic(arrays["lngrowth_x"], arrays["lngrowth_c"]),
                     source=used, recipe=recipe if used == "camb" else "full")


@dataclass(frozen=True)
class FcollTable:
    """f_coll and its redshift derivatives tabulated for one (cosmology, T_min, model).

    Attributes
    ----------
    z : ndarray, shape (n,)
        Redshifts, increasing.
    m_min : ndarray, shape (n,)
        Minimum halo mass, M_sun.
    fcoll : ndarray, shape (n,)
    dfdz_total, dfdz_fixed_mass, dfdz_ares : ndarray, shape (n,)
        The three derivatives of :meth:`HMFTables.dfcoll_dz` (negative).
    """

    z: FloatArray
    m_min: FloatArray
    fcoll: FloatArray
    dfdz_total: FloatArray
    dfdz_fixed_mass: FloatArray
    dfdz_ares: FloatArray


@lru_cache(maxsize=64)
def fcoll_table(cosmo: Cosmology = DEFAULT_COSMOLOGY, t_min: float = 1.0e4, model: str = "ST",
                z_min: float = 0.0, z_max: float = 60.0, dz: float = 0.05) -> FcollTable:
    """Tabulate f_coll on a fine z grid (ARES's HMF-table layout), cached.

    The physical model does not need it (closed-form evaluations are as fast as table
    look-ups); it is for inspection, plots and comparisons with ARES tables.

    Parameters
    ----------
    cosmo : Cosmology
    t_min : float
        Minimum virial temperature, K.
    model : {"ST", "PS"}
    z_min, z_max, dz : float
        Redshift grid.

    Returns
    -------
    FcollTable
    """
    if not (t_min > 0 and math.isfinite(t_min)):
        raise ConfigError("t_min", t_min, "a finite temperature > 0 K")
    if not (0.0 <= z_min < z_max and dz > 0):
        raise ConfigError("dz", (z_min, z_max, dz), "0 <= z_min < z_max and dz > 0")
    tab = hmf_tables(cosmo, model)
    z = z_min + dz * np.arange(int(round((z_max - z_min) / dz)) + 1)
    return FcollTable(z=z, m_min=m_min(t_min, z, cosmo), fcoll=tab.fcoll(z, t_min),
                      dfdz_total=tab.dfcoll_dz(z, t_min, "total"),
                      dfdz_fixed_mass=tab.dfcoll_dz(z, t_min, "fixed_mass"),
                      dfdz_ares=tab.dfcoll_dz(z, t_min, "ares"))
