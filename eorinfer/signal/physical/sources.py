"""Sources tied to the growth of the collapsed fraction, and their local radiation fields.

SIGNAL_MODEL.md sections 4.3-5. With the degenerate parameters of Mirocha et al. (2015)
(T_min, xi_LW = f_star N_lw, xi_X = f_star f_X, xi_UV = f_star f_esc N_ion) every rate is
proportional to the growth rate of the collapsed fraction, dF/dt = |dF/dz| (1+z) H(z):

* Ly-alpha background (photon units): J_alpha = c (1+z)^2 / (4 pi H Delta nu)
  xi_LW rho_b0 dF/dt / m_b;
* X-ray emissivity (comoving, erg s^-1 cm^-3): eps_X = b_X c_X xi_X rho_b0 dF/dt, with
  c_X = 2.6e39 erg s^-1 (M_sun yr^-1)^-1 in 0.5-8 keV and b_X the band factor to the emitted
  band (1.9361 for alpha_X = -1.5 over 0.2-30 keV);
* bubble growth rate k_CGM = 0.8188 (1 + y) xi_UV dF/dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.signal.cosmology import (
    C_LIGHT,
    DELTA_NU_LW,
    EV,
    K_BOLTZ,
    MSUN_G,
    YEAR_S,
    Cosmology,
)
from eorinfer.signal.hmf import (
    DELTA_C,
    DFDZ_WEIGHTS,
    ST_A,
    HMFTables,
    ST_a,
    ST_p,
    hmf_tables,
    m_min,
)
from eorinfer.utils.kernels import optional_extension

_physical_c = optional_extension("eorinfer.signal.physical._physical_c")  # setup.py

C_X = 2.6e39  # erg s^-1 (M_sun / yr)^-1, 0.5-8 keV (Mineo et al. 2012)
E_X_EV = 500.0  # eV, ARES pop_Ex: the energy of the representative X-ray photon
UV_FRACTION = 0.8188  # share of N_ion (13.6-100 eV) counted for bubble growth (13.6-24.6 eV)
M_MIN_FLOOR = 1.0  # M_sun, the bottom of the sigma(M) table


def xray_band_factor(alpha_x: float = -1.5, emin_kev: float = 0.2, emax_kev: float = 30.0,
                     norm_band_kev: tuple[float, float] = (0.5, 8.0)) -> float:
    """Emitted over normalisation-band energy for L_E ~ E^alpha_x (1.9361 for the defaults)."""
    if not (0 < emin_kev < emax_kev):
        raise ConfigError("emin_x", emin_kev, f"0 < emin_x < emax_x = {emax_kev} keV")

    def band(lo: float, hi: float) -> float:
        if abs(alpha_x + 1.0) < 1e-12:
            return math.log(hi / lo)
        return (hi ** (alpha_x + 1.0) - lo ** (alpha_x + 1.0)) / (alpha_x + 1.0)

    return band(emin_kev, emax_kev) / band(*norm_band_kev)


@dataclass(frozen=True)
class SourceRates:
    """Source terms on a redshift grid for a batch of parameter vectors.

    All arrays have shape (n_z, n_batch).

    Attributes
    ----------
    dfcoll_dt : ndarray
        Growth rate of the collapsed fraction in the model's convention, s^-1.
    j_alpha : ndarray
        Ly-alpha intensity, photons s^-1 cm^-2 Hz^-1 sr^-1.
    eps_x : ndarray
        Proper X-ray emissivity, erg s^-1 cm^-3.
    ion_x : ndarray
        X-ray photons emitted per hydrogen atom per second, s^-1 (multiply by the
        ionisations per photon).
    heat_x : ndarray
        2 eps_x / (3 k_B n_H), K s^-1 (multiply by f_heat and divide by n_tot / n_H).
    k_cgm : ndarray
        Bubble growth rate per unit neutral fraction, s^-1.
    """

    dfcoll_dt: FloatArray
    j_alpha: FloatArray
    eps_x: FloatArray
    ion_x: FloatArray
    heat_x: FloatArray
    k_cgm: FloatArray


@dataclass(frozen=True)
class SourceModel:
    """Cosmology, HMF and SED choices that turn (T_min, xi's) into source rates.

    Parameters
    ----------
    cosmo : Cosmology
    tables : HMFTables
    dfdz_kind : str
        ``"ares"`` or ``"total"`` (see :meth:`HMFTables.dfcoll_dz`).
    band_factor : float
        X-ray emitted-band over normalisation-band luminosity.
    """

    cosmo: Cosmology
    tables: HMFTables
    dfdz_kind: str
    band_factor: float

    @classmethod
    def build(cls, cosmo: Cosmology, hmf_model: str = "ST", dfdz_kind: str = "ares",
              alpha_x: float = -1.5, emin_x: float = 0.2, emax_x: float = 30.0,
              tables: str = "auto", recipe: str = "full") -> SourceModel:
        """Assemble from options.

        The HMF tables are cached per cosmology; ``tables`` is their source and ``recipe``
        their recipe (see :func:`~eorinfer.signal.hmf.hmf_tables`).
        """
        return cls(cosmo, hmf_tables(cosmo, hmf_model, source=tables, recipe=recipe), dfdz_kind,
                   xray_band_factor(alpha_x, emin_x, emax_x))

    def dfcoll_dt(self, z: FloatArray, t_min: FloatArray) -> FloatArray:
        """dF/dt > 0 in s^-1 for z (n_z,) and t_min (n_batch,) -> (n_z, n_batch)."""
        z2 = np.asarray(z, dtype=float)[:, None]
        t2 = np.asarray(t_min, dtype=float)[None, :]
        # below the sigma(M) table (T_min of a few K) hold M_min at the table floor
        t_floor = (M_MIN_FLOOR / m_min(1.0, z2, self.cosmo)) ** (2.0 / 3.0)
        t2 = np.maximum(t2, t_floor)
        dfdz = self.tables.dfcoll_dz(z2, t2, self.dfdz_kind)
        return np.maximum(-dfdz, 0.0) * (1.0 + z2) * self.cosmo.hubble(z2)

    def rates(self, z: FloatArray, xi: FloatArray, dfdt: FloatArray | None = None
              ) -> SourceRates:
        """Source terms for z (n_z,) and xi (n_batch, 4) = (T_min, xi_LW, xi_X, xi_UV).

        ``dfdt`` (n_z, n_batch), when given, is :meth:`dfcoll_dt` computed elsewhere.
        """
        c = self.cosmo
        z = np.asarray(z, dtype=float)
        xi = np.atleast_2d(np.asarray(xi, dtype=float))
        if dfdt is None:
            dfdt = self.dfcoll_dt(z, xi[:, 0])
        nh = c.n_H(z)[:, None]
        j_alpha, eps_x = self._radiation(z, xi, dfdt)
        ion_x = eps_x / (E_X_EV * EV * nh)
        heat_x = 2.0 * eps_x / (3.0 * K_BOLTZ * nh)
        k_cgm = UV_FRACTION * (1.0 + c.y_he) * xi[:, 3] * dfdt
        return SourceRates(dfdt, j_alpha, eps_x, ion_x, heat_x, k_cgm)

    def _radiation(self, z: FloatArray, xi: FloatArray, dfdt: FloatArray
                   ) -> tuple[FloatArray, FloatArray]:
        """J_alpha [photon units] and eps_X [erg s^-1 cm^-3], (n_z, n_batch), from dF/dt."""
        c = self.cosmo
        zp1 = (1.0 + z)[:, None]
        hub = c.hubble(z)[:, None]
        rho_dot = c.rho_b0 * dfdt  # g s^-1 cm^-3 (comoving) per unit f_star
        j_alpha = (C_LIGHT / (4.0 * math.pi) * zp1**2 / hub / DELTA_NU_LW
                   * xi[:, 1] * rho_dot / c.mean_baryon_mass)
        eps_x = self.band_factor * C_X * xi[:, 2] * rho_dot * (YEAR_S / MSUN_G) * zp1**3
        return j_alpha, eps_x

    def rates_c(self, z: FloatArray, xi: FloatArray) -> SourceRates:
        """:meth:`rates` with the compiled kernel (the same numbers to rounding).

        ion_x, heat_x, k_cgm and dF/dt are the kernel's (transposed views of
        :meth:`node_rates_c`); J_alpha and eps_X follow from dF/dt as in :meth:`rates`.
        """
        z = np.asarray(z, dtype=float)
        xi = np.atleast_2d(np.asarray(xi, dtype=float))
        ion_x, heat_x, k_cgm, dfdt = self.node_rates_c(z, xi).transpose(0, 2, 1)
        return SourceRates(dfdt, *self._radiation(z, xi, dfdt), ion_x, heat_x, k_cgm)

    def node_rates_c(self, z: FloatArray, xi: FloatArray) -> FloatArray:
        """The integrator's source terms from the compiled kernel, vector-major.

        The same expressions as :meth:`rates` (and :meth:`dfcoll_dt`,
        :meth:`HMFTables.dfcoll_dz`) evaluated in one pass in C, without the (n_z, n_batch)
        temporaries; they agree with :meth:`rates` to rounding (libm against numpy's exp).

        Parameters
        ----------
        z : ndarray, shape (n_z,)
            Redshifts.
        xi : ndarray, shape (n_batch, 4)
            (T_min, xi_LW, xi_X, xi_UV).

        Returns
        -------
        ndarray, shape (4, n_batch, n_z)
            ion_x [s^-1], heat_x [K s^-1], k_cgm [s^-1] and dF/dt [s^-1] (see
            :class:`SourceRates`).

        Raises
        ------
        ConfigError
            If the compiled kernel is not built.
        """
        if _physical_c is None:
            raise ConfigError("signal.kernel", "c", "'numpy': the compiled kernel "
                              "eorinfer.signal.physical._physical_c is not built")
        c, tab = self.cosmo, self.tables
        z = np.ascontiguousarray(z, dtype=float)
        xi = np.atleast_2d(np.asarray(xi, dtype=float))
        lnm1, dlnm_dz, lnd, dlnd_dz = tab._zfactors(z)
        t_floor = (M_MIN_FLOOR / m_min(1.0, z, c)) ** (2.0 / 3.0)
        zp1 = 1.0 + z
        nh = c.n_H(z)
        zrows = np.stack([lnm1, dlnm_dz, lnd, dlnd_dz, np.log(t_floor), zp1, c.hubble(z),
                          zp1**3, E_X_EV * EV * nh, 3.0 * K_BOLTZ * nh])
        vrows = np.stack([np.log(xi[:, 0]), self.band_factor * C_X * xi[:, 2],
                          UV_FRACTION * (1.0 + c.y_he) * xi[:, 3]])
        weight = DFDZ_WEIGHTS[self.dfdz_kind]
        ps = tab.model == "PS"
        mult0 = math.sqrt(2.0 / math.pi) if ps else ST_A * math.sqrt(2.0 * ST_a / math.pi)
        consts = (weight, DELTA_C, float(ps), ST_A, ST_a, ST_p, mult0, c.rho_b0,
                  YEAR_S / MSUN_G)
        spline = tab._lnsigma
        out = np.empty((4, xi.shape[0], z.size))
        _physical_c.node_rates(np.ascontiguousarray(spline.x), np.ascontiguousarray(spline.c),
                               zrows, vrows, consts, out)
        return out
