"""The physical global 21 cm model after Mirocha (2012, 2014) / ARES: :class:`PhysicalModel`."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.signal.base import ParamSpec, SignalModel, SignalOutput, freq_to_z, z_to_freq
from eorinfer.signal.cosmology import (
    C_LIGHT,
    DEFAULT_COSMOLOGY,
    J21_PHOTON,
    MPC_CM,
    MSUN_G,
    SIGMA_T,
    YEAR_S,
    Cosmology,
)
from eorinfer.signal.physical.conventions import Convention, get_convention
from eorinfer.signal.physical.reference import integrate_reference
from eorinfer.signal.physical.solver import (
    C_AVAILABLE,
    State,
    bubble_recombination_rate,
    bubble_step,
    build_grid,
    initial_state,
    integrate_compiled,
    integrate_fast,
    resolve_kernel,
    time_between,
)
from eorinfer.signal.physical.sources import SourceModel
from eorinfer.signal.recombination import dark_ages_history
from eorinfer.signal.spin import collisional_coupling, delta_tb, lya_coupling
from eorinfer.signal.spline import PiecewiseCubic
from eorinfer.signal.turning import find_turning_points

PARAMETERISATIONS = ("direct", "xi")
METHODS = ("fast", "reference")

_DIRECT = (
    ParamSpec("T_min", 1.0e4, "K", 0.0, np.inf, "minimum virial temperature of star-forming "
              "haloes", open_lower=True),
    ParamSpec("f_star", 0.1, "", 0.0, 1.0, "star-formation efficiency", open_lower=True),
    ParamSpec("N_lw", 9690.0, "photons/baryon", 0.0, np.inf,
              "photons per baryon in 10.2-13.6 eV"),
    ParamSpec("f_X", 1.0, "", 0.0, np.inf, "X-ray luminosity in units of 2.6e39 erg/s per "
              "M_sun/yr (0.5-8 keV)"),
    ParamSpec("N_ion", 4000.0, "photons/baryon", 0.0, np.inf,
              "ionising photons per baryon (13.6-100 eV)"),
    ParamSpec("f_esc", 0.1, "", 0.0, 1.0, "escape fraction of ionising photons",
              open_lower=True),
)
_XI = (
    _DIRECT[0],
    ParamSpec("xi_LW", 969.0, "photons/baryon", 0.0, np.inf, "f_star N_lw"),
    ParamSpec("xi_X", 0.1, "", 0.0, np.inf, "f_star f_X"),
    ParamSpec("xi_UV", 40.0, "photons/baryon", 0.0, np.inf, "f_star f_esc N_ion"),
)


@dataclass(frozen=True)
class PhysicalHistory:
    """Histories of one physical-model evaluation, on the integration grid (z decreasing).

    Attributes
    ----------
    z : ndarray, shape (n,)
    nu_mhz : ndarray, shape (n,)
        Observed 21 cm frequency of each z, MHz.
    dtb : ndarray, shape (n,)
        delta T_b, mK.
    T_K, T_S, T_gamma : ndarray, shape (n,)
        Bulk-IGM kinetic, spin and CMB temperatures, K.
    J_alpha : ndarray, shape (n,)
        Ly-alpha intensity in units of J21 = 1e-21 erg s^-1 cm^-2 Hz^-1 sr^-1.
    x_alpha, x_c : ndarray, shape (n,)
        Wouthuysen-Field and collisional couplings.
    Q, x_HII, x_e, x_bar : ndarray, shape (n,)
        Bubble filling factor, bulk-IGM ionised and electron fractions, and the volume
        average Q + (1 - Q) x_HII.
    dfcoll_dt : ndarray, shape (n,)
        Growth rate of the collapsed fraction used for the sources, s^-1.
    sfrd : ndarray, shape (n,) or None
        Comoving star-formation-rate density, M_sun yr^-1 cMpc^-3 (direct parameterisation).
    """

    z: FloatArray
    nu_mhz: FloatArray
    dtb: FloatArray
    T_K: FloatArray
    T_S: FloatArray
    T_gamma: FloatArray
    J_alpha: FloatArray
    x_alpha: FloatArray
    x_c: FloatArray
    Q: FloatArray
    x_HII: FloatArray
    x_e: FloatArray
    x_bar: FloatArray
    dfcoll_dt: FloatArray
    sfrd: FloatArray | None

    def as_dict(self) -> dict[str, FloatArray]:
        """Name -> array, for :attr:`SignalOutput.histories` (``sfrd`` only when known)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        if out["sfrd"] is None:
            del out["sfrd"]
        return out


def _take_rows(values: FloatArray, rows: np.ndarray) -> FloatArray:
    """``values[rows]`` for (n_nodes, n_batch) values, gathered along the memory order.

    The compiled integrator returns vector-major arrays seen transposed; gathering their
    rows one vector at a time reads each vector's nodes from one stretch of memory (the
    same numbers as ``values[rows]``, in an F-ordered array).
    """
    if values.ndim == 2 and values.shape[1] > 1 and values.T.flags.c_contiguous:
        return values.T[:, rows].T
    return values[rows]


def _interp_rows(s_nodes: FloatArray, values: FloatArray, s_req: FloatArray,
                 transform: Callable[[FloatArray], FloatArray] | None = None) -> FloatArray:
    """Linear interpolation in s of (n_nodes, n_batch) values onto s_req (n_req,).

    ``transform`` (e.g. ``np.log``) is applied to the two bracketing rows of each s_req
    only, which gives the same numbers as interpolating ``transform(values)``.
    """
    s_asc = s_nodes[::-1]
    idx = np.clip(np.searchsorted(s_asc, s_req) - 1, 0, s_asc.size - 2)
    w = ((s_req - s_asc[idx]) / (s_asc[idx + 1] - s_asc[idx]))[:, None]
    last = s_nodes.size - 1  # node i of the ascending order is row last - i of values
    lo, hi = _take_rows(values, last - idx), _take_rows(values, last - idx - 1)
    if transform is not None:
        lo, hi = transform(lo), transform(hi)
    return lo * (1.0 - w) + hi * w


class PhysicalModel(SignalModel):
    """Two-zone physical model of the global 21 cm signal (ARES ``problem_type=101``).

    Sources tied to the growth of the Sheth-Tormen collapsed fraction above M_min(T_min)
    emit Ly-alpha/LW photons (Wouthuysen-Field coupling), X-rays (heating and partial
    ionisation of the bulk IGM) and ionising UV (growth of fully ionised bubbles, filling
    factor Q). Radiation fields are local (no radiative transfer). The state
    (Q; x_HII, x_e, T_K) is evolved from z_i = 60 to z_f (default 5); above z_i the
    recombination-era history is used (J_alpha = 0). See SIGNAL_MODEL.md sections 1-7.

    Parameters
    ----------
    convention : {"ares", "consistent"} or Convention
        ``ares`` reproduces ARES's implementation choices so results compare with published
        ARES runs: (1) ARES's dF/dz (total derivative minus once more the M_min boundary
        term, ~0.87 x the total); (2) f_heat = 0.15 and f_ion = 0.3908 fixed (SvS85 at
        x_e = 0); (3) (1 + f_ion)(E_X - 13.6 eV)/13.6 eV = 49.7 ionisations per 500 eV
        photon; (4) a (1 - Q) factor on the bubble source term, case-A recombination;
        plus ARES's x_e/x_HII initial offset, n_tot = n_H (1 + x_e), a matter-only clock
        and Q capped at 0.999. ``consistent`` fixes these: (1) the total derivative of
        f_coll[z, M_min(z)]; (2) f_heat(x_e) and (3) 1 + f_ion(x_e)(E_X - 13.6)/13.6
        ionisations per photon from Shull & van Steenberg (1985) with the bulk x_e;
        (4) no (1 - Q) factor, case-B recombination on n_e = (1 + y) n_H Q; helium in the
        particle number, x_HII = x_e initially, dt/dz with Lambda, Q capped at 1.
        (See :mod:`eorinfer.signal.physical.conventions`; a custom :class:`Convention`
        switches the items one by one.)
    parameterisation : {"direct", "xi"}
        ``direct``: (T_min, f_star, N_lw, f_X, N_ion, f_esc); ``xi``: the degenerate
        combinations (T_min, xi_LW = f_star N_lw, xi_X = f_star f_X,
        xi_UV = f_star f_esc N_ion) on which the signal alone depends.
    cosmology : Cosmology, optional
        Default: ARES's 'user' cosmology.
    hmf_model : {"ST", "PS"}
        Sheth-Tormen (ARES default) or Press-Schechter.
    alpha_x, emin_x, emax_x : float
        X-ray SED L_E ~ E^alpha_x emitted over [emin_x, emax_x] keV (normalised in 0.5-8 keV).
    z_initial, z_final : float
        Redshift range of the ODE (frequencies above nu(z_final) are refused).
    n_steps : int
        Steps of the fast integrator (uniform in ln(1+z)). With 400, halving the step
        changes delta T_b by < 0.06 mK over the suggested priors (median 0.007 mK).
    method : {"fast", "reference"}
        The fixed-grid exponential integrator, or ``solve_ivp`` LSODA (rtol 1e-8; slow,
        for cross-checks).
    tables : {"auto", "camb", "builtin"}
        Source of the dark-ages history and of the transfer function behind f_coll:
        CAMB's (shipped for the default cosmology; built with camb for others), the
        package's own recombination ODE and Eisenstein-Hu fit, or ``"auto"`` (CAMB's, and
        the built-in ones with a warning when camb would be needed and is missing). The
        sources used are in :attr:`table_sources`. The CAMB f_coll tables follow the
        convention's ``hmf_recipe``: ARES's table recipe for ``ares``
        (:mod:`eorinfer.signal.ares_hmf`), the full CAMB transfer function for
        ``consistent``.
    kernel : {"c", "numpy"}, optional
        Kernel of the fast integrator: the compiled extension (the same numbers as the
        Python-float path, for one vector or a batch) or Python/numpy; None takes
        :data:`eorinfer.signal.physical.solver.KERNEL` ("c" when built, unless
        ``EORINFER_PURE_PYTHON=1``).

    References
    ----------
    Mirocha J., 2014, MNRAS 443, 1211. Mirocha J., Skory S., Burns J. O., Wise J. H., 2012,
    ApJ 756, 94. Mirocha J., Harker G. J. A., Burns J. O., 2015, ApJ 813, 11.
    Furlanetto S. R., 2006, MNRAS 371, 867.
    """

    name = "physical"

    def __init__(self, convention: str | Convention = "ares", parameterisation: str = "direct",
                 cosmology: Cosmology | None = None, hmf_model: str = "ST",
                 alpha_x: float = -1.5, emin_x: float = 0.2, emax_x: float = 30.0,
                 z_initial: float = 60.0, z_final: float = 5.0, n_steps: int = 400,
                 method: str = "fast", tables: str = "auto", kernel: str | None = None
                 ) -> None:
        self.convention = (convention if isinstance(convention, Convention)
                           else get_convention(convention))
        if parameterisation not in PARAMETERISATIONS:
            raise ConfigError("signal.parameterisation", parameterisation,
                              "one of " + ", ".join(PARAMETERISATIONS))
        if method not in METHODS:
            raise ConfigError("signal.method", method, "one of " + ", ".join(METHODS))
        if not (2.0 <= z_final < z_initial <= 200.0):
            raise ConfigError("signal.z_final", (z_final, z_initial),
                              "2 <= z_final < z_initial <= 200")
        if not (isinstance(n_steps, int | np.integer) and 20 <= n_steps <= 100000):
            raise ConfigError("signal.n_steps", n_steps, "an integer in [20, 100000]")
        self.parameterisation = parameterisation
        self.params = _DIRECT if parameterisation == "direct" else _XI
        self.cosmo = cosmology or DEFAULT_COSMOLOGY
        self.method = method
        self.kernel = resolve_kernel(kernel)
        self.z_initial, self.z_final, self.n_steps = float(z_initial), float(z_final), n_steps
        self.sources = SourceModel.build(self.cosmo, hmf_model, self.convention.dfdz,
                                         alpha_x, emin_x, emax_x, tables=tables,
                                         recipe=self.convention.hmf_recipe)
        self._dark = dark_ages_history(self.cosmo, source=tables)
        self.table_sources = {"dark_ages": self._dark.source,
                              "transfer": self.sources.tables.source}
        """Which recipe each table came from ("camb" or "builtin")."""
        self._cache: tuple[bytes, State] | None = None

    def __setstate__(self, state: dict) -> None:
        # a pickle made where the compiled kernel is built may be loaded where it is not
        if state.get("kernel", "numpy") == "c" and not C_AVAILABLE:
            state["kernel"] = "numpy"
        state.setdefault("kernel", resolve_kernel(None))
        self.__dict__.update(state)

    # --- parameters ------------------------------------------------------------------------
    def xi(self, theta: FloatArray) -> FloatArray:
        """(T_min, xi_LW, xi_X, xi_UV) for theta (n_batch, n_param) -> (n_batch, 4)."""
        th = np.atleast_2d(np.asarray(theta, dtype=float))
        if self.parameterisation == "xi":
            return th
        t_min, f_star, n_lw, f_x, n_ion, f_esc = th.T
        return np.stack([t_min, f_star * n_lw, f_star * f_x, f_star * f_esc * n_ion], axis=1)

    @property
    def nu_max_mhz(self) -> float:
        """Highest frequency the model covers (z = z_final), MHz."""
        return float(z_to_freq(self.z_final))

    # --- solving -----------------------------------------------------------------------------
    def _grid(self):  # noqa: ANN202 - internal
        return build_grid(self.cosmo, self.convention, self.z_initial, self.z_final,
                          self.n_steps)

    def _initial(self) -> tuple[float, float]:
        return float(self._dark.T_gas(self.z_initial)), float(self._dark.x_e(self.z_initial))

    def solve_state(self, xi: FloatArray, method: str | None = None) -> State:
        """Integrate the two-zone ODE for xi (n_batch, 4); returns the state on the grid."""
        method = method or self.method
        grid = self._grid()
        t0, x0 = self._initial()
        if method == "reference":
            states = [integrate_reference(self.convention, self.cosmo, self.sources, row,
                                          grid.z, t0, x0) for row in np.atleast_2d(xi)]
            return State(z=grid.z, **{k: np.concatenate([getattr(s, k) for s in states],
                                                        axis=1)
                                      for k in ("Q", "x_HII", "x_e", "T_K")})
        if self.kernel == "c":
            return integrate_compiled(self.convention, self.cosmo, grid,
                                      self.sources.node_rates_c(grid.z, xi), t0, x0)
        rates = self.sources.rates(grid.z, xi)
        return integrate_fast(self.convention, self.cosmo, grid, rates, t0, x0, self.kernel)

    def _observables(self, z: FloatArray, xi: FloatArray, state: State, couplings: bool = True
                     ) -> dict[str, FloatArray]:
        """Gas state, couplings, T_S and delta T_b at redshifts z (n_z,) -> (n_z, n_batch).

        ``couplings=False`` leaves out ``x_alpha`` and ``x_c`` (not needed for delta T_b
        alone; :func:`delta_tb` computes them internally).
        """
        c = self.cosmo
        nb = xi.shape[0]
        z = np.asarray(z, dtype=float)
        inside = z <= self.z_initial
        shape = (z.size, nb)
        tk, xh, xe, q = (np.empty(shape) for _ in range(4))
        jal = np.zeros(shape)
        dfdt = np.zeros(shape)
        if inside.any():
            sel = slice(None) if inside.all() else inside  # a slice copies faster than a mask
            s_req = np.log1p(z[sel])
            s_nodes = np.log1p(state.z)
            tk[sel] = np.exp(_interp_rows(s_nodes, state.T_K, s_req, np.log))
            xh[sel] = _interp_rows(s_nodes, state.x_HII, s_req)
            xe[sel] = _interp_rows(s_nodes, state.x_e, s_req)
            rates = self.sources.rates_c if self.kernel == "c" else self.sources.rates
            r = rates(z[sel], xi)
            jal[sel] = r.j_alpha
            dfdt[sel] = r.dfcoll_dt
            q[sel] = self._bubbles_between_nodes(z[sel], xi, state, r.k_cgm)
        if (~inside).any():
            zo = z[~inside]
            tk[~inside] = self._dark.T_gas(zo)[:, None]
            x_e_rec = self._dark.x_e(zo)[:, None]
            _, x_hii, _, _ = initial_state(self.convention, c.y_he, 1.0, 1.0)
            xe[~inside] = x_e_rec
            xh[~inside] = x_e_rec * x_hii
            q[~inside] = 0.0
        zz = z[:, None]
        x_bar = q + (1.0 - q) * xh
        ts, dtb = delta_tb(zz, tk, jal, x_HII=xh, x_e=xe, x_ion=x_bar, cosmo=c)
        out = {"T_K": tk, "x_HII": xh, "x_e": xe, "Q": q, "x_bar": x_bar, "J_alpha": jal,
               "T_S": ts, "dtb": dtb, "dfcoll_dt": dfdt}
        if couplings:
            nh = c.n_H(zz)
            out["x_alpha"] = lya_coupling(zz, jal, cosmo=c)
            out["x_c"] = collisional_coupling(zz, tk, nh * (1 - xh), nh * xe, c)
        return out

    def _bubbles_between_nodes(self, z: FloatArray, xi: FloatArray, state: State,
                               k_req: FloatArray) -> FloatArray:
        """Q at z (n,) from the node before it, stepped as the integrator steps."""
        zn = state.z
        left = np.clip(np.searchsorted(-zn, -z, side="right") - 1, 0, zn.size - 1)
        k_nodes = state.k_cgm if state.k_cgm is not None else self.sources.rates(zn, xi).k_cgm
        conv, c = self.convention, self.cosmo
        dt = time_between(c, conv, zn[left], z)[:, None]
        r0 = bubble_recombination_rate(conv, c, zn[left])[:, None]
        r1 = bubble_recombination_rate(conv, c, z)[:, None]
        return bubble_step(conv, _take_rows(state.Q, left), _take_rows(k_nodes, left), r0,
                           k_req, r1, dt)

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        z = freq_to_z(freq_mhz)
        if np.any(z < self.z_final - 1e-9):
            raise ConfigError("freq_mhz", float(np.max(freq_mhz)),
                              f"frequencies <= {self.nu_max_mhz:.3f} MHz (z >= z_final = "
                              f"{self.z_final}); lower z_final to go higher")
        if theta.shape[0] == 1:  # share the integration with turning_points, tau_e, ...
            xi, state = self._cached_state(theta[0])
        else:
            xi = self.xi(theta)
            state = self.solve_state(xi)
        return self._observables(z, xi, state, couplings=False)["dtb"].T

    # --- full evaluation ---------------------------------------------------------------------
    def _single_state(self, theta: FloatArray) -> tuple[FloatArray, State]:
        return self._cached_state(self._as_theta(theta))

    def _cached_state(self, theta: FloatArray) -> tuple[FloatArray, State]:
        """xi (1, 4) and state of one parameter vector (n_param,); the last one is kept."""
        key = np.asarray(theta, dtype=float).tobytes() + self.method.encode()
        xi = self.xi(theta)
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, self.solve_state(xi))
        return xi, self._cache[1]

    def solve(self, theta: FloatArray | Mapping[str, float] | None = None) -> PhysicalHistory:
        """Histories of one parameter vector on the integration grid.

        Parameters
        ----------
        theta : ndarray, shape (n_param,), or mapping, optional
            Parameters (None: defaults).

        Returns
        -------
        PhysicalHistory
        """
        xi, state = self._single_state(theta)
        obs = {k: v[:, 0] for k, v in self._observables(state.z, xi, state).items()}
        sfrd = None
        if self.parameterisation == "direct":
            f_star = float(np.atleast_2d(self._as_theta(theta))[0, 1])
            sfrd = (f_star * self.cosmo.rho_b0 * obs["dfcoll_dt"] * YEAR_S * MPC_CM**3
                    / MSUN_G)
        obs["J_alpha"] = obs["J_alpha"] / J21_PHOTON
        return PhysicalHistory(z=state.z.copy(), nu_mhz=z_to_freq(state.z),
                               T_gamma=self.cosmo.T_gamma(state.z), sfrd=sfrd, **obs)

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """Turning points B, C, D (nu in MHz, delta T_b in mK) within z_final <= z <= z_i.

        delta T_b is computed exactly at the integration nodes and interpolated with a cubic
        spline in frequency (linear interpolation of the state would pin the flat trough to
        nodes); extrema are found on a 0.02 MHz grid and refined exactly on the spline (zeros
        of its derivative, :meth:`~eorinfer.signal.spline.PiecewiseCubic.extremum`).
        Missing points are None.
        """
        xi, state = self._single_state(theta)
        nu_nodes = z_to_freq(state.z)  # ascending (z decreasing)
        dtb_nodes = self._observables(state.z, xi, state, couplings=False)["dtb"][:, 0]
        spline = PiecewiseCubic.not_a_knot(nu_nodes, dtb_nodes)
        nu_lo, nu_hi = float(nu_nodes[0]), float(nu_nodes[-1])
        grid = np.linspace(nu_lo, nu_hi, int(math.ceil((nu_hi - nu_lo) / 0.02)) + 1)
        return find_turning_points(grid, spline(grid), spline)

    def tau_e(self, theta: FloatArray) -> float:
        """Thomson optical depth to z_i.

        n_e = (1 + y) n_H [Q + (1 - Q) x_HII] (He I ionised with H) between z_final and z_i;
        hydrogen and He I fully ionised below z_final, He II ionised below z = 3.
        """
        _, state = self._single_state(theta)
        c = self.cosmo
        z_hi = state.z[::-1]
        xb = (state.Q + (1.0 - state.Q) * state.x_HII)[::-1, 0]
        z_lo = np.linspace(0.0, self.z_final, 401)
        xl = np.where(z_lo <= 3.0, 1.0 + 2.0 * c.y_he, 1.0 + c.y_he) / (1.0 + c.y_he)
        z_all = np.concatenate([z_lo, z_hi[1:]])
        x_all = np.concatenate([xl, xb[1:]])
        dtau = (SIGMA_T * C_LIGHT * (1.0 + c.y_he) * c.n_H(z_all) * x_all
                / ((1.0 + z_all) * c.hubble(z_all)))
        return float(np.trapezoid(dtau, z_all))

    def histories(self, theta: FloatArray) -> dict[str, FloatArray]:
        """:meth:`solve` as a dict (``z``, ``J_alpha`` [J21], ``T_K``, ``T_S``, ``Q``, ...)."""
        return self.solve(theta).as_dict()

    def evaluate(self, freq_mhz: FloatArray,
                 theta: FloatArray | Mapping[str, float] | None = None) -> SignalOutput:
        """Spectrum, turning points, tau_e and histories from one integration.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz (<= :attr:`nu_max_mhz`).
        theta : ndarray, shape (n_param,), or mapping, optional
            Parameters (None: defaults).

        Returns
        -------
        SignalOutput
        """
        theta = self._as_theta(theta)
        freq = np.asarray(freq_mhz, dtype=float)
        dtb = self(freq, theta)
        return SignalOutput(freq_mhz=freq, dtb_mk=dtb, turning_points=self.turning_points(theta),
                            tau_e=self.tau_e(theta), histories=self.histories(theta))
