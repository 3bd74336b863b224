"""CAMB as the source of the dark-ages history and of the linear matter transfer function.

ARES reads both ingredients from CAMB-based tables (SIGNAL_MODEL.md sections 3 and 4.2). This
module is the package's only contact with ``camb`` (an optional dependency,
``pip install "eorinfer[camb]"``): it is imported lazily, only when a table for a cosmology has
to be *built*. The default cosmology's tables are shipped with the package
(:mod:`eorinfer.signal.shipped`), so a default run never imports it.

The package's :class:`~eorinfer.signal.cosmology.Cosmology` maps onto CAMB as a flat universe
(``omk = 0``: Omega_Lambda = 1 - Omega_m - Omega_r, as in
:meth:`~eorinfer.signal.cosmology.Cosmology.efunc_rad`) with H0 = 100 h, ombh2 = Omega_b h^2,
omch2 = (Omega_m - Omega_b) h^2, massless neutrinos only (nnu = N_eff, mnu = 0), YHe = Y,
TCMB = T_cmb and the primordial index ns; CAMB's Recfast recombination, reionisation off.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, EorinferError
from eorinfer.signal.cosmology import Cosmology

TABLE_SOURCES = ("auto", "camb", "builtin")
"""Where a table comes from: ``camb``; ``builtin`` (the package's own ODE / Eisenstein-Hu);
``auto`` = ``camb`` if a CAMB table is cached or shipped or camb is installed, else ``builtin``
with a :class:`CambFallbackWarning`."""

K_MAX_CAMB = 500.0
"""Largest wavenumber CAMB evolves, Mpc^-1. Beyond it the transfer function continues with the
Eisenstein-Hu shape, matched at K_MAX_CAMB (against a CAMB run to 2000 Mpc^-1, sigma(M)
changes by 4e-5 at 1e5 M_sun and 1.1e-3 at 1e4 M_sun; docs/physical_model.md)."""

INSTALL_HINT = 'pip install "eorinfer[camb]"'


class CambMissingError(EorinferError, ImportError):
    """``camb`` is needed to build a table (a cosmology without cached or shipped tables)."""

    def __init__(self, what: str) -> None:
        super().__init__(f"{what} for this cosmology needs camb, which is not installed: "
                         f"{INSTALL_HINT} (or use the built-in tables, source='builtin')")


class CambFallbackWarning(UserWarning):
    """A table was built with the package's own (less accurate) recipe: camb is missing."""


def check_source(source: str) -> str:
    """Validate a table source name (one of :data:`TABLE_SOURCES`)."""
    if source not in TABLE_SOURCES:
        raise ConfigError("signal.tables", source, "one of " + ", ".join(TABLE_SOURCES))
    return source


def warn_fallback(what: str, accuracy: str) -> None:
    """One-line warning that ``what`` uses the built-in recipe (camb missing)."""
    warnings.warn(f"camb is not installed: {what} for this cosmology uses the built-in recipe "
                  f"({accuracy}); {INSTALL_HINT} for CAMB's", CambFallbackWarning, stacklevel=3)


def _camb(what: str) -> Any:
    try:
        import camb  # lazy and optional: only to build a table
    except ImportError as exc:
        raise CambMissingError(what) from exc
    return camb


def camb_params(cosmo: Cosmology, what: str = "a CAMB table", mnu_ev: float = 0.0) -> Any:
    """``camb.CAMBparams`` for ``cosmo`` (flat, massless neutrinos, Recfast, no reionisation).

    Parameters
    ----------
    cosmo : Cosmology
    what : str
        Named in the :class:`CambMissingError` if camb is absent.
    mnu_ev : float
        Mass of one massive neutrino, eV, on top of Omega_m (0: all massless; the ARES recipe
        of :mod:`eorinfer.signal.ares_hmf` uses the ``hmf`` package's 0.06 eV).

    Returns
    -------
    camb.CAMBparams
    """
    camb = _camb(what)
    h = cosmo.h
    pars = camb.CAMBparams(WantCls=False, DoLensing=False, Want_CMB=False,
                           Want_CMB_lensing=False)
    massive = ({"num_massive_neutrinos": 1, "neutrino_hierarchy": "degenerate",
                "standard_neutrino_neff": cosmo.N_eff} if mnu_ev > 0
               else {"num_massive_neutrinos": 0})
    pars.set_cosmology(H0=100.0 * h, ombh2=cosmo.omega_b * h * h,
                       omch2=(cosmo.omega_m - cosmo.omega_b) * h * h, omk=0.0, mnu=mnu_ev,
                       nnu=cosmo.N_eff, YHe=cosmo.Y, TCMB=cosmo.T_cmb, **massive)
    pars.InitPower.set_params(ns=cosmo.ns, As=2.1e-9)  # amplitude irrelevant: sigma8 rescales
    pars.Reion.Reionization = False
    return pars


def thermal_history(cosmo: Cosmology, z: FloatArray) -> tuple[FloatArray, FloatArray]:
    """CAMB/Recfast gas temperature and electron fraction at redshifts ``z``.

    Parameters
    ----------
    cosmo : Cosmology
    z : ndarray, shape (n,)
        Redshifts.

    Returns
    -------
    T_gas : ndarray, shape (n,)
        Baryon temperature ``T_b``, K.
    x_e : ndarray, shape (n,)
        n_e / n_H (helium electrons included; helium is neutral below z ~ 1600).
    """
    camb = _camb("the dark-ages history")
    pars = camb_params(cosmo, "the dark-ages history")
    pars.WantTransfer = False
    res = camb.get_background(pars)
    ev = res.get_background_redshift_evolution(np.asarray(z, dtype=float), ["T_b", "x_e"],
                                               format="array")
    return np.array(ev[:, 0]), np.array(ev[:, 1])


def linear_results(cosmo: Cosmology, kmax: float = K_MAX_CAMB, mnu_ev: float = 0.0,
                   k_per_logint: int = 0) -> Any:
    """CAMB results with the z = 0 linear matter transfer function up to ``kmax`` [Mpc^-1].

    ``mnu_ev`` as in :func:`camb_params`; ``k_per_logint`` is CAMB's k sampling (0: CAMB's
    default).
    """
    camb = _camb("the matter power spectrum")
    pars = camb_params(cosmo, "the matter power spectrum", mnu_ev)
    pars.set_matter_power(redshifts=[0.0], kmax=kmax, k_per_logint=k_per_logint)
    return camb.get_results(pars)


def matter_transfer(results: Any, cosmo: Cosmology) -> tuple[FloatArray, FloatArray]:
    """Total-matter transfer function of a :func:`linear_results`, normalised to 1 at low k.

    Returns
    -------
    k : ndarray, shape (n,)
        Wavenumbers, Mpc^-1 (no h), increasing.
    T : ndarray, shape (n,)
        T(k) / T(k_min).
    """
    data = results.get_matter_transfer_data().transfer_data  # (vars, k, z); k in h/Mpc
    k = np.array(data[0, :, 0]) * cosmo.h
    t_tot = np.array(data[6, :, 0])  # Transfer_tot (CAMB's 7th variable)
    return k, t_tot / t_tot[0]


def camb_sigma_r(results: Any, cosmo: Cosmology, radius_mpc: FloatArray) -> FloatArray:
    """CAMB's own top-hat sigma(R) at z = 0, rescaled so that its sigma_8 is ``cosmo.sigma8``.

    Parameters
    ----------
    results : camb.CAMBdata
        From :func:`linear_results`.
    cosmo : Cosmology
    radius_mpc : ndarray
        Radii, Mpc (no h).

    Returns
    -------
    ndarray
    """
    sig = np.asarray(results.get_sigmaR(np.asarray(radius_mpc, dtype=float),
                                        hubble_units=False), dtype=float).ravel()
    return sig * cosmo.sigma8 / float(results.get_sigma8_0())


GROWTH_RADIUS_MPC = 0.1
"""Top-hat radius (Mpc, ~2e8 M_sun) of CAMB's growth factor sigma(R, z) / sigma(R, 0); the
ratio is scale-independent to 2e-4 from 11.8 Mpc to 50 kpc at z <= 30."""
GROWTH_ZP1_MAX, GROWTH_N_Z = 401.0, 121
"""CAMB's growth factor is tabulated at GROWTH_N_Z redshifts uniform in ln(1 + z) up to
1 + z = GROWTH_ZP1_MAX (the physical model starts at z <= 200)."""


def camb_growth(cosmo: Cosmology) -> tuple[FloatArray, FloatArray]:
    """CAMB's linear growth of the total matter, D(z) = sigma(R, z) / sigma(R, 0).

    A solution of the perturbation equations with radiation and baryons (the growing mode
    gets the Meszaros term during matter domination), unlike the integral
    D ~ E(a) int da / (a E)^3 that ``hmf`` and ARES use, which is exact only without
    radiation: CAMB's is 0.45, 0.76, 1.54, 2.32 % higher at z = 6, 10, 20, 30.

    Returns
    -------
    zp1 : ndarray, shape (GROWTH_N_Z,)
        1 + z, increasing from 1.
    D : ndarray, shape (GROWTH_N_Z,)
        D(0) = 1.
    """
    camb = _camb("the growth factor")
    pars = camb_params(cosmo, "the growth factor")
    zp1 = np.exp(np.linspace(0.0, np.log(GROWTH_ZP1_MAX), GROWTH_N_Z))
    pars.set_matter_power(redshifts=list(zp1[::-1] - 1.0), kmax=50.0)
    res = camb.get_results(pars)
    sig = np.asarray(res.get_sigmaR(np.array([GROWTH_RADIUS_MPC]), hubble_units=False),
                     dtype=float).ravel()  # in the order of res.transfer_redshifts
    order = np.argsort(np.asarray(res.transfer_redshifts, dtype=float))
    sig = sig[order]
    return 1.0 + np.asarray(res.transfer_redshifts, dtype=float)[order], sig / sig[0]


def transfer_on(k_mpc: FloatArray, k_camb: FloatArray, t_camb: FloatArray,
                shape: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """Interpolate CAMB's transfer function onto ``k_mpc``, continuing it outside CAMB's range.

    Inside ``[k_camb[0], k_camb[-1]]``: a not-a-knot cubic spline of ln T in ln k. Outside: the
    fallback ``shape`` (the Eisenstein-Hu transfer function) scaled to meet CAMB at the ends
    (T -> 1 at low k; the small-scale ln k / k^2 fall-off at high k).

    Parameters
    ----------
    k_mpc : ndarray, shape (n,)
        Output wavenumbers, Mpc^-1.
    k_camb, t_camb : ndarray, shape (m,)
        CAMB's wavenumbers (Mpc^-1, increasing) and transfer function.
    shape : callable
        ``shape(k) -> T(k)``, the continuation's shape.

    Returns
    -------
    ndarray, shape (n,)
    """
    from eorinfer.signal.spline import PiecewiseCubic

    k = np.asarray(k_mpc, dtype=float)
    sp = PiecewiseCubic.not_a_knot(np.log(k_camb), np.log(t_camb))
    out = np.exp(sp(np.log(k)))
    ends = shape(np.array([k_camb[0], k_camb[-1]]))
    lo, hi = k < k_camb[0], k > k_camb[-1]
    out[lo] = shape(k[lo]) * t_camb[0] / ends[0]
    out[hi] = shape(k[hi]) * t_camb[-1] / ends[1]
    return out


def load_with_fallback(what: str, accuracy: str, source: str,
                       load: Callable[[str], dict[str, FloatArray]]
                       ) -> tuple[str, dict[str, FloatArray]]:
    """Resolve a table source and load the table: the one policy for every CAMB table.

    Parameters
    ----------
    what : str
        The table, for the messages (``"the dark-ages history"``).
    accuracy : str
        The built-in recipe's accuracy, for the fallback warning.
    source : {"auto", "camb", "builtin"}
    load : callable
        ``load("camb" | "builtin") -> arrays``: a cached / shipped table or a fresh build;
        raises :class:`CambMissingError` when a CAMB build is needed and camb is missing.

    Returns
    -------
    used : str
        ``"camb"`` or ``"builtin"``.
    arrays : dict of str to ndarray
    """
    check_source(source)
    if source != "builtin":
        try:
            return "camb", load("camb")
        except CambMissingError:
            if source == "camb":
                raise
            warn_fallback(what, accuracy)
    return "builtin", load("builtin")
