"""ARES's recipe for its halo-mass-function tables, for the ``ares`` convention.

ARES (``ares.physics.HaloMassFunction``) builds its f_coll tables with the ``hmf`` package
(``MassFunction``, Sheth-Tormen, top-hat window) and differs from a full CAMB calculation in
two documented ways, both reproduced here (measured against ``hmf`` 3.5.2 run with ARES's
settings: docs/physical_model.md, "ARES's table recipe"):

* **CAMB's k range.** ARES hands CAMB ``kmax = np.log(hmf_transfer_kmax)`` with
  ``hmf_transfer_kmax = 100``, i.e. CAMB evolves the transfer function only to
  k = ln 100 = 4.6 Mpc^-1 (``k_per_logint = 11``), and ``hmf`` continues it beyond with the
  Eisenstein & Hu shape matched at the last CAMB point. sigma(M) is then +1.8 / +0.75 /
  +0.37 / +0.18 / +0.05 % above the full CAMB result at 1e5 / 1e6 / 1e7 / 1e8 / 1e9 M_sun:
  the dominant difference (f_coll +3 to +9 % at z = 15-30).
* **hmf's cosmology.** ARES passes only Om0, Ob0 and H0 to ``hmf``; the rest is ``hmf``'s
  default astropy cosmology (Planck18: T_cmb = 2.7255 K, N_eff = 3.046, one 0.06 eV
  neutrino that is *not* part of Om0). The neutrino enters CAMB (sigma(M) -0.045 % after the
  sigma_8 normalisation) and the growth factor through astropy's E(z)
  (D -0.04 % at z = 10, +0.05 % at z = 30, against the package's massless-neutrino E(z)).

With both, the sigma(M) and D(z) splines match ``hmf``'s to 1e-4 and f_coll(z, T_min = 1e4 K)
matches ARES's table to 0.05 % at z = 6-30 (tests/signal/test_ares_hmf.py). The recipe needs
camb to build; the default cosmology's table is shipped (:mod:`eorinfer.signal.shipped`).
"""

from __future__ import annotations

import math

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal import camb_backend
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.eh98 import eh98_transfer

ARES_CAMB_KMAX = math.log(100.0)
"""CAMB's largest wavenumber in ARES's tables, Mpc^-1: ARES passes ``np.log(100)``."""
ARES_CAMB_K_PER_LOGINT = 11
"""ARES's ``hmf_transfer_k_per_logint``."""
HMF_M_NU_EV = 0.06
"""The massive neutrino of ``hmf``'s default astropy cosmology, eV."""
HMF_T_CMB, HMF_N_EFF = 2.7255, 3.046
"""``hmf``'s default astropy cosmology's CMB temperature (K) and N_eff (ARES does not pass them)."""


def hmf_cosmology(cosmo: Cosmology) -> Cosmology:
    """``cosmo`` with ``hmf``'s default T_cmb and N_eff (what ARES's tables are built with)."""
    return Cosmology(omega_m=cosmo.omega_m, omega_l=cosmo.omega_l, omega_b=cosmo.omega_b,
                     h=cosmo.h, sigma8=cosmo.sigma8, ns=cosmo.ns, Y=cosmo.Y, T_cmb=HMF_T_CMB,
                     N_eff=HMF_N_EFF)


def transfer(cosmo: Cosmology, k_mpc: FloatArray) -> FloatArray:
    """ARES's z = 0 total-matter transfer function on ``k_mpc`` [Mpc^-1] (needs camb).

    CAMB to :data:`ARES_CAMB_KMAX` with the 0.06 eV neutrino, continued with the
    Eisenstein-Hu shape beyond (as ``hmf``'s ``extrapolate_with_eh``).
    """
    hc = hmf_cosmology(cosmo)
    res = camb_backend.linear_results(hc, ARES_CAMB_KMAX, HMF_M_NU_EV, ARES_CAMB_K_PER_LOGINT)
    k_c, t_c = camb_backend.matter_transfer(res, hc)
    return camb_backend.transfer_on(k_mpc, k_c, t_c, lambda q: eh98_transfer(q, hc))


def efunc(cosmo: Cosmology, z: FloatArray) -> FloatArray:
    """H(z) / H0 of ``hmf``'s astropy cosmology (radiation and the 0.06 eV neutrino).

    Parameters
    ----------
    cosmo : Cosmology
        Omega_m, Omega_b and h are taken from it (as ARES passes them).
    z : ndarray
        Redshifts.

    Returns
    -------
    ndarray
    """
    from astropy.cosmology import FlatLambdaCDM  # lazy: only to build a table

    astro = FlatLambdaCDM(H0=100.0 * cosmo.h, Om0=cosmo.omega_m, Ob0=cosmo.omega_b,
                          Tcmb0=HMF_T_CMB, Neff=HMF_N_EFF, m_nu=[0.0, 0.0, HMF_M_NU_EV])
    return np.asarray(astro.efunc(np.asarray(z, dtype=float)), dtype=float)
