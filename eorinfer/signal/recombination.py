"""Recombination-era (dark ages) history: residual ionisation x_e(z) and gas temperature T_gas(z).

The replacement for ARES's downloaded CosmoRec table (SIGNAL_MODEL.md section 3) has two
sources (``dark_ages_history(..., source=)``):

* ``"camb"`` (the default whenever a CAMB table is shipped or cached or camb is installed):
  CAMB's Recfast history, ``T_b`` and ``x_e`` from
  ``get_background_redshift_evolution`` with reionisation off
  (:mod:`eorinfer.signal.camb_backend`), tabulated on the grid below;
* ``"builtin"``, the no-CAMB fallback, the package's own ODE described next. Against CAMB it
  is 0.3-0.5 % low in T_gas at z = 10-60 and 1-1.5 % low in x_e (docs/physical_model.md).

Hydrogen recombination follows the effective three-level atom of Peebles (1968) in the
RECFAST form (Seager, Sasselov & Scott 1999): case-B recombination with the RECFAST fit and
fudge factor F = 1.14, photo-ionisation from n = 2 by detailed balance at T_gamma, the
two-photon 2s-1s decay (8.2246 s^-1) and the redshifting of Lyman-alpha photons in the
Peebles C factor. The gas temperature obeys

    dT/dt = -2 H T + (8 sigma_T a_R T_gamma^4 / 3 m_e c) x_e / (1 + y + x_e) (T_gamma - T),

with radiation included in H (without it T_gas is ~0.5 % too high). The integration starts in
Saha equilibrium at z = 1700 (helium is taken as fully recombined; it changes x_e only above
z ~ 1600) and runs to z = 0 with ``solve_ivp`` (LSODA, rtol 1e-8).

The integration (~0.1 s plus the scipy import) runs once per cosmology: the tabulated history
is kept in memory and on disk (an ``.npz`` in ``<cache_root>/signal``, see
:func:`eorinfer.utils.cache.cached_arrays`), and interpolated with numpy alone.

References
----------
Peebles P. J. E., 1968, ApJ 153, 1. Seager S., Sasselov D., Scott D., 1999, ApJ 523, L1.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer._version import __version__
from eorinfer.errors import ConfigError
from eorinfer.signal import camb_backend
from eorinfer.signal.cosmology import (
    DEFAULT_COSMOLOGY,
    EV,
    H_PLANCK,
    K_BOLTZ,
    LAMBDA_LYA,
    M_E,
    RYDBERG_EV,
    Cosmology,
)
from eorinfer.signal.spline import PiecewiseCubic
from eorinfer.utils.cache import cache_key, cached_arrays

Z_START = 1700.0
LAMBDA_2S1S = 8.2246  # s^-1
RECFAST_FUDGE = 1.14
_SAHA_CONST = (2.0 * math.pi * M_E * K_BOLTZ / H_PLANCK**2) ** 1.5  # cm^-3 K^-1.5
_B1_K = RYDBERG_EV * EV / K_BOLTZ  # 157 800 K
_B2_K = _B1_K / 4.0  # binding energy of n = 2
HISTORY_VERSION = 1
"""Version of the integration recipe and table layout: bump it when they change, so that
stale files in the disk cache are not used."""
Z_NODES = ((Z_START, 200.0, 751), (200.0, 0.0, 2001))  # output grid: two linspace pieces
CAMB_HISTORY_VERSION = 1
"""As :data:`HISTORY_VERSION`, for the history tabulated from CAMB."""
FALLBACK_ACCURACY = "own recombination ODE: T_gas 0.3-0.5 % low at z = 10-60"


def alpha_b_recfast(T: FloatArray | float, fudge: float = RECFAST_FUDGE) -> FloatArray:
    """Case-B hydrogen recombination coefficient (Pequignot et al. 1991 fit), cm^3 s^-1."""
    t4 = np.asarray(T, dtype=float) / 1.0e4
    return fudge * 1.0e-13 * 4.309 * t4**-0.6166 / (1.0 + 0.6703 * t4**0.5300)


def saha_xe(z: float, cosmo: Cosmology) -> float:
    """Hydrogen ionised fraction in Saha equilibrium at T = T_gamma(z)."""
    T = float(cosmo.T_gamma(z))
    rhs = _SAHA_CONST * T**1.5 * math.exp(-_B1_K / T) / float(cosmo.n_H(z))
    # x^2 / (1 - x) = rhs
    return 0.5 * (-rhs + math.sqrt(rhs * rhs + 4.0 * rhs))


def _rhs(z: float, state: FloatArray, cosmo: Cosmology) -> list[float]:
    """d(x_e, T)/dz of the three-level atom plus the gas-temperature equation."""
    x, T = float(state[0]), float(state[1])
    x = min(max(x, 0.0), 1.0)
    tg = float(cosmo.T_gamma(z))
    nh = float(cosmo.n_H(z))
    hub = float(cosmo.hubble_rad(z))
    alpha = float(alpha_b_recfast(T))
    # photo-ionisation rate from n=2, detailed balance at T_gamma
    beta = alpha * _SAHA_CONST * tg**1.5 * math.exp(-_B2_K / tg)
    n1s = nh * (1.0 - x)
    k_fac = LAMBDA_LYA**3 / (8.0 * math.pi * hub)
    c_pee = (1.0 + k_fac * LAMBDA_2S1S * n1s) / (1.0 + k_fac * (LAMBDA_2S1S + beta) * n1s)
    # beta * exp(-h nu_alpha / kT) = alpha * S * T^1.5 * exp(-B1/kT)
    beta_lya = alpha * _SAHA_CONST * tg**1.5 * math.exp(-_B1_K / tg)
    dxdt = -(x * x * nh * alpha - beta_lya * (1.0 - x)) * c_pee
    y = cosmo.y_he
    dTdt = -2.0 * hub * T + float(cosmo.compton_rate(z)) * x / (1.0 + y + x) * (tg - T)
    dtdz = -1.0 / ((1.0 + z) * hub)
    return [dxdt * dtdz, dTdt * dtdz]


@dataclass(frozen=True)
class DarkAges:
    """Tabulated no-astrophysics history with interpolators.

    Attributes
    ----------
    z_grid : ndarray, shape (n,)
        Redshifts, increasing, from 0 to :data:`Z_START`.
    T_gas_grid : ndarray, shape (n,)
        Gas kinetic temperature, K.
    x_e_grid : ndarray, shape (n,)
        Electron fraction n_e / n_H (hydrogen only).
    """

    z_grid: FloatArray
    T_gas_grid: FloatArray
    x_e_grid: FloatArray
    _spline: PiecewiseCubic  # not-a-knot cubic spline of T_gas_grid against z_grid
    source: str = "builtin"  # "camb" (CAMB/Recfast) or "builtin" (the package's own ODE)

    def _check(self, z: FloatArray) -> FloatArray:
        z = np.asarray(z, dtype=float)
        if z.size and (np.nanmin(z) < self.z_grid[0] or np.nanmax(z) > self.z_grid[-1]):
            bad = float(np.nanmin(z)) if np.nanmin(z) < self.z_grid[0] else float(np.nanmax(z))
            raise ConfigError("z", bad, f"redshifts in [{self.z_grid[0]}, {self.z_grid[-1]}]")
        return z

    def T_gas(self, z: FloatArray | float) -> FloatArray:
        """Gas temperature without astrophysical heating (cubic interpolation), K."""
        return self._spline(self._check(z))

    def x_e(self, z: FloatArray | float) -> FloatArray:
        """Residual electron fraction (linear interpolation)."""
        return np.interp(self._check(z), self.z_grid, self.x_e_grid)


def _solve(cosmo: Cosmology, rtol: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    from scipy.integrate import solve_ivp  # lazy: only when the history is not cached

    x0 = saha_xe(Z_START, cosmo)
    z_eval = z_grid()[::-1]
    sol = solve_ivp(_rhs, (Z_START, 0.0), [x0, float(cosmo.T_gamma(Z_START))],
                    method="LSODA", t_eval=z_eval, rtol=rtol, atol=[1e-12, 1e-10],
                    args=(cosmo,))
    if not sol.success:  # pragma: no cover - numerical failure
        raise RuntimeError(f"dark-ages integration failed: {sol.message}")
    order = np.argsort(sol.t)
    return sol.t[order], sol.y[1][order], sol.y[0][order]


_NAMES = ("z", "T_gas", "x_e", "T_gas_c")


def z_grid() -> FloatArray:
    """The tabulation redshifts, increasing: :data:`Z_NODES` (0-200 by 0.1, 200-1700 by 2)."""
    return np.unique(np.concatenate([np.linspace(*piece) for piece in Z_NODES]))


def _build_arrays(cosmo: Cosmology, rtol: float = 1e-8,
                  source: str = "builtin") -> dict[str, FloatArray]:
    if source == "camb":
        z = z_grid()
        T, x = camb_backend.thermal_history(cosmo, z)
    else:
        z, T, x = _solve(cosmo, rtol)
    return {"z": z, "T_gas": T, "x_e": x, "T_gas_c": PiecewiseCubic.not_a_knot(z, T).c}


def _valid_arrays(arrays: dict[str, FloatArray]) -> bool:
    """Shapes, finiteness and range of a loaded history (a damaged cache file fails)."""
    z = arrays["z"]
    n = sum(piece[2] for piece in Z_NODES) - 1
    return (z.shape == (n,) and arrays["T_gas"].shape == (n,) and arrays["x_e"].shape == (n,)
            and arrays["T_gas_c"].shape == (4, n - 1)
            and all(np.all(np.isfinite(v)) for v in arrays.values())
            and bool(np.all(np.diff(z) > 0)) and z[0] == 0.0 and z[-1] == Z_START)


def history_cache_key(cosmo: Cosmology, rtol: float = 1e-8, source: str = "camb") -> str:
    """Disk-cache key of a history: cosmology, grid, recipe version, package version.

    Parameters
    ----------
    cosmo : Cosmology
    rtol : float
        The built-in integration's tolerance (not part of a CAMB history's key).
    source : {"camb", "builtin"}
    """
    if source == "camb":
        return "dark-ages-" + cache_key("dark_ages_camb", CAMB_HISTORY_VERSION, __version__,
                                        dataclasses.astuple(cosmo), Z_NODES)
    return "dark-ages-" + cache_key("dark_ages", HISTORY_VERSION, __version__,
                                    dataclasses.astuple(cosmo), rtol, Z_NODES,
                                    RECFAST_FUDGE, LAMBDA_2S1S)


@lru_cache(maxsize=16)
def dark_ages_history(cosmo: Cosmology = DEFAULT_COSMOLOGY, rtol: float = 1e-8,
                      use_cache: bool = True, source: str = "auto") -> DarkAges:
    """Recombination-era history for a cosmology (cached per cosmology).

    Parameters
    ----------
    cosmo : Cosmology
    rtol : float
        Relative tolerance of the built-in LSODA integration.
    use_cache : bool
        Read / write the tabulated history in the disk cache (``<cache_root>/signal``; also
        off when ``$EORINFER_NO_CACHE`` is set) and the shipped tables. A cached history equals
        a freshly built one bit for bit.
    source : {"auto", "camb", "builtin"}
        ``"camb"``: CAMB/Recfast (a cached or shipped table, else built with camb, ~0.1 s;
        :class:`~eorinfer.signal.camb_backend.CambMissingError` if camb is missing);
        ``"builtin"``: the package's own ODE; ``"auto"``: ``"camb"``, falling back to
        ``"builtin"`` with a :class:`~eorinfer.signal.camb_backend.CambFallbackWarning` when
        camb would be needed and is missing.

    Returns
    -------
    DarkAges
        With ``T_gas(z)`` [K] (cubic) and ``x_e(z)`` (linear) on z in [0, 1700]; ``.source``
        says which recipe was used.
    """
    def load(src: str) -> dict[str, FloatArray]:
        return cached_arrays("signal", history_cache_key(cosmo, rtol, src), _NAMES,
                             lambda: _build_arrays(cosmo, rtol, src), check=_valid_arrays,
                             use_cache=use_cache)

    used, a = camb_backend.load_with_fallback("the dark-ages history", FALLBACK_ACCURACY,
                                              source, load)
    return DarkAges(z_grid=a["z"], T_gas_grid=a["T_gas"], x_e_grid=a["x_e"],
                    _spline=PiecewiseCubic(a["z"], a["T_gas_c"]), source=used)
