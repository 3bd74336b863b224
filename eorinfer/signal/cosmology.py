"""Background cosmology and physical constants for the global 21 cm models.

Everything is in cgs units unless a name says otherwise (``_MHZ``, ``_EV``, ...).
The defaults of :class:`Cosmology` are ARES's ``cosmology_name='user'`` values
(SIGNAL_MODEL.md section 2), so that results can be compared with published ARES runs.

Two Hubble rates are provided on purpose:

* :meth:`Cosmology.hubble` -- ``H0 sqrt(Om (1+z)^3 + OL)``, *without* radiation, which is what
  ARES uses for every astrophysical rate, for the 21 cm optical depth and for J_alpha;
* :meth:`Cosmology.hubble_rad` -- with radiation (photons plus massless neutrinos), needed to
  get the recombination-era gas temperature and the linear growth factor right to better than
  a per cent (SIGNAL_MODEL.md sections 3 and 4.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError

# --- physical constants (cgs, CODATA 2018) -------------------------------------------------
C_LIGHT = 2.99792458e10  # cm s^-1
H_PLANCK = 6.62607015e-27  # erg s
K_BOLTZ = 1.380649e-16  # erg K^-1
M_E = 9.1093837015e-28  # g
M_P = 1.67262192369e-24  # g
M_H = M_P + M_E  # g, hydrogen atom (as ARES: m_p + m_e)
SIGMA_T = 6.6524587321e-25  # cm^2
A_RAD = 7.565733250e-15  # erg cm^-3 K^-4, radiation constant 4 sigma_SB / c
G_NEWTON = 6.67430e-8  # cm^3 g^-1 s^-2
EV = 1.602176634e-12  # erg
RYDBERG_EV = 13.605693122994  # eV
E_HI_EV = RYDBERG_EV  # hydrogen ionisation energy, eV
MPC_CM = 3.0856775814913673e24  # cm
YEAR_S = 365.25 * 86400.0  # s (Julian year)
MSUN_G = 1.98847e33  # g

# --- 21 cm and Lyman-alpha constants (ARES values) ------------------------------------------
NU21_HZ = 1.420405751768e9  # Hz
A10 = 2.85e-15  # s^-1, Einstein coefficient of the 21 cm line (ARES value)
T_STAR = 0.068  # K, h nu_21 / k_B
E_LYA_EV = 0.75 * RYDBERG_EV  # eV, Lyman-alpha (3/4 Ry)
NU_LYA = E_LYA_EV * EV / H_PLANCK  # Hz
NU_LL = RYDBERG_EV * EV / H_PLANCK  # Hz, Lyman limit
LAMBDA_LYA = C_LIGHT / NU_LYA  # cm
DELTA_NU_LW = NU_LL - NU_LYA  # Hz, Lyman-alpha to Lyman limit (8.2246e14)
J21 = 1.0e-21  # erg s^-1 cm^-2 Hz^-1 sr^-1
J21_PHOTON = J21 / (H_PLANCK * NU_LYA)  # photons s^-1 cm^-2 Hz^-1 sr^-1 (6.1166e-11)

_H100 = 1.0e7 / MPC_CM  # s^-1, 100 km/s/Mpc


@dataclass(frozen=True)
class Cosmology:
    """Flat LCDM background (frozen, hashable: usable as a cache key).

    Parameters
    ----------
    omega_m, omega_l, omega_b : float
        Density parameters today of matter, dark energy and baryons.
    h : float
        H0 / (100 km s^-1 Mpc^-1).
    sigma8 : float
        rms linear density fluctuation in 8 Mpc/h top-hat spheres today.
    ns : float
        Scalar spectral index.
    Y : float
        Primordial helium mass fraction.
    T_cmb : float
        CMB temperature today, K.
    N_eff : float
        Effective number of (massless) neutrino species, for the radiation density.

    Notes
    -----
    Defaults are ARES's ``cosmology_name='user'`` parameters.
    """

    omega_m: float = 0.3089
    omega_l: float = 0.6911
    omega_b: float = 0.0486
    h: float = 0.6774
    sigma8: float = 0.8159
    ns: float = 0.9667
    Y: float = 0.2453
    T_cmb: float = 2.7255
    N_eff: float = 3.046

    def __post_init__(self) -> None:
        checks = {
            "omega_m": (self.omega_m, 0.0, 2.0), "omega_l": (self.omega_l, -1.0, 2.0),
            "omega_b": (self.omega_b, 0.0, self.omega_m), "h": (self.h, 0.2, 2.0),
            "sigma8": (self.sigma8, 0.1, 3.0), "ns": (self.ns, 0.5, 1.5),
            "Y": (self.Y, 0.0, 0.5), "T_cmb": (self.T_cmb, 1.0, 5.0),
            "N_eff": (self.N_eff, 0.0, 10.0),
        }
        for name, (value, lo, hi) in checks.items():
            if not (math.isfinite(value) and lo < value <= hi):
                raise ConfigError(f"cosmology.{name}", value, f"a value in ({lo}, {hi}]")

    @classmethod
    def planck18(cls) -> Cosmology:
        """Planck 2018 TT,TE,EE+lowE best fit (approximately what stock ARES reads).

        Values from SIGNAL_MODEL.md section 2; use the defaults to compare with ARES runs
        made with ``cosmology_name='user'``.
        """
        return cls(omega_m=0.3158, omega_l=0.6842, omega_b=0.04939, h=0.6732, sigma8=0.8120,
                   ns=0.96605, Y=0.2454)

    # --- derived scalars -------------------------------------------------------------------
    @property
    def H0(self) -> float:
        """Hubble constant, s^-1."""
        return self.h * _H100

    @property
    def rho_crit0(self) -> float:
        """Critical density today, g cm^-3."""
        return 3.0 * self.H0**2 / (8.0 * math.pi * G_NEWTON)

    @property
    def rho_b0(self) -> float:
        """Mean baryon density today, g cm^-3 (comoving)."""
        return self.omega_b * self.rho_crit0

    @property
    def rho_m0(self) -> float:
        """Mean matter density today, g cm^-3 (comoving)."""
        return self.omega_m * self.rho_crit0

    @property
    def rho_m0_msun_mpc3(self) -> float:
        """Mean matter density today in M_sun Mpc^-3 (comoving)."""
        return self.rho_m0 * MPC_CM**3 / MSUN_G

    @property
    def y_he(self) -> float:
        """Helium-to-hydrogen number ratio y = n_He / n_H = Y / [4 (1 - Y)]."""
        return self.Y / (4.0 * (1.0 - self.Y))

    @property
    def n_H0(self) -> float:
        """Hydrogen number density today, cm^-3 (comoving)."""
        return (1.0 - self.Y) * self.rho_b0 / M_H

    @property
    def mean_baryon_mass(self) -> float:
        """Mean mass per baryonic nucleus, g: m_H / [(1 - Y)(1 + y)]."""
        return M_H / ((1.0 - self.Y) * (1.0 + self.y_he))

    @property
    def omega_r(self) -> float:
        """Radiation density parameter (photons + massless neutrinos)."""
        orh2 = 2.47e-5 * (self.T_cmb / 2.725) ** 4 * (1.0 + 0.2271 * self.N_eff)
        return orh2 / self.h**2

    # --- functions of redshift -------------------------------------------------------------
    def hubble(self, z: FloatArray | float) -> FloatArray:
        """Hubble rate without radiation (ARES convention), s^-1."""
        zp1 = 1.0 + np.asarray(z, dtype=float)
        return self.H0 * np.sqrt(self.omega_m * zp1**3 + self.omega_l)

    def efunc_rad(self, z: FloatArray | float) -> FloatArray:
        """E(z) = H(z)/H0 with radiation, flat (Omega_Lambda -> 1 - Om - Or)."""
        zp1 = 1.0 + np.asarray(z, dtype=float)
        o_l = 1.0 - self.omega_m - self.omega_r
        return np.sqrt(self.omega_m * zp1**3 + self.omega_r * zp1**4 + o_l)

    def hubble_rad(self, z: FloatArray | float) -> FloatArray:
        """Hubble rate with radiation, s^-1 (dark-ages ODE and growth factor)."""
        return self.H0 * self.efunc_rad(z)

    def omega_m_z(self, z: FloatArray | float) -> FloatArray:
        """Matter density parameter at redshift z (no radiation, as ARES)."""
        zp1 = 1.0 + np.asarray(z, dtype=float)
        return self.omega_m * zp1**3 / (self.omega_m * zp1**3 + self.omega_l)

    def n_H(self, z: FloatArray | float) -> FloatArray:
        """Proper hydrogen number density at z, cm^-3."""
        return self.n_H0 * (1.0 + np.asarray(z, dtype=float)) ** 3

    def T_gamma(self, z: FloatArray | float) -> FloatArray:
        """CMB temperature at z, K."""
        return self.T_cmb * (1.0 + np.asarray(z, dtype=float))

    def compton_rate(self, z: FloatArray | float) -> FloatArray:
        """Compton coupling prefactor 8 sigma_T a_R T_gamma^4 / (3 m_e c), s^-1.

        Multiply by x_e / (1 + f_He + x_e) for the rate at which T_K relaxes to T_gamma.
        """
        tg = self.T_gamma(z)
        return 8.0 * SIGMA_T * A_RAD * tg**4 / (3.0 * M_E * C_LIGHT)

    def dtdz(self, z: FloatArray | float, radiation: bool = False) -> FloatArray:
        """dt/dz = -1 / [(1+z) H(z)], s.

        Parameters
        ----------
        z : float or ndarray
        radiation : bool
            Use :meth:`hubble_rad` instead of :meth:`hubble`.
        """
        hub = self.hubble_rad(z) if radiation else self.hubble(z)
        return -1.0 / ((1.0 + np.asarray(z, dtype=float)) * hub)


DEFAULT_COSMOLOGY = Cosmology()
