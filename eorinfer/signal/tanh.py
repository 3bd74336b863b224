"""tanh parameterisation of the global 21 cm signal (Harker et al. 2016; ARES ``tanh_model``).

SIGNAL_MODEL.md section 8.1. With the step S(z; z0, dz) = [1 + tanh((z0 - z)/dz)] / 2:

- J_alpha(z) = J0 S(z; z_J, dz_J), J0 in units of J_21 (converted to photon units with
  :data:`~eorinfer.signal.cosmology.J21_PHOTON` before the Wouthuysen-Field coupling);
- T_K(z) = T0 S(z; z_T, dz_T) + T_gas(z), the step *added* to the no-astrophysics gas
  temperature of :func:`~eorinfer.signal.recombination.dark_ages_history`;
- x_i(z) = x0 S(z; z_x, dz_x), entering only as (1 - x_i) in the optical depth;
- T_S from :mod:`eorinfer.signal.spin` with x_HII = 0 in x_c and n_e = x_e,rec(z) n_H;
  delta T_b linear in tau with ARES's prefactor;
- optional nuisance (``nuisance=True``): delta T_b -> s_T delta T_b + b_T (mK) and the
  frequency relabelling nu -> s_nu nu + b_nu (MHz).

Speed: everything that does not depend on theta (z, T_gamma, T_gas, n_H, the x_c and x_alpha
prefactors, the saturated amplitude) is computed once per frequency grid and cached, and a
batch of parameter vectors is evaluated in one vectorised pass. The algebra used is

    1 - T_gamma/T_S = x_tot (1 - T_gamma/T_K) / (1 + x_tot),  x_tot = x_c + x_alpha,

which is exact (T_S is never near ARES's 1e10 K cap for T_K <= 1e9 K). Two kernels implement
it: numpy (always available; call-overhead bound at ~1-2 us per array operation) and the
optional compiled extension ``eorinfer.signal._tanh_c`` (``_tanh_c.c``, built by setup.py when
a C compiler is present), which evaluates the same algebra channel by channel in one call.
:data:`KERNEL` says which one :class:`TanhModel` uses by default.
:func:`tanh_reference` is the straightforward per-channel implementation through
:func:`eorinfer.signal.spin.delta_tb`, kept for tests and the benchmark.

References
----------
Harker G. J. A., Mirocha J., Burns J. O., Pritchard J. R., 2016, MNRAS 455, 3829.
Mirocha J., Harker G. J. A., Burns J. O., 2015, ApJ 813, 11.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.signal.base import NU21_MHZ, ParamSpec, SignalModel, freq_to_z
from eorinfer.signal.cosmology import (
    C_LIGHT,
    DEFAULT_COSMOLOGY,
    J21_PHOTON,
    SIGMA_T,
    Cosmology,
)
from eorinfer.signal.recombination import Z_START, dark_ages_history
from eorinfer.signal.spin import (
    KAPPA_EH,
    KAPPA_EH_T,
    KAPPA_HH,
    KAPPA_HH_T,
    collisional_coupling,
    delta_tb,
    lya_coupling_constant,
    saturated_amplitude,
)
from eorinfer.utils.kernels import default_kernel, optional_extension, resolve_kernel

_tanh_c = optional_extension("eorinfer.signal._tanh_c")  # the optional kernel (setup.py)

C_AVAILABLE: bool = _tanh_c is not None
"""Whether the compiled kernel ``eorinfer.signal._tanh_c`` is built and importable."""

KERNEL: str = default_kernel(_tanh_c)
"""Default kernel of :class:`TanhModel`: "c" when built, "numpy" without it or when the
environment sets ``EORINFER_PURE_PYTHON=1`` (read at import)."""

_POS = {"lower": 0.0, "open_lower": True}
TANH_PARAMS = (
    ParamSpec("J0", 10.0, "J21", lower=0.0, doc="Ly-alpha background amplitude"),
    ParamSpec("zJ", 20.0, "", lower=0.0, doc="Ly-alpha step redshift"),
    ParamSpec("dzJ", 3.0, "", doc="Ly-alpha step width", **_POS),
    ParamSpec("T0", 1000.0, "K", lower=0.0, upper=1e9, doc="heating amplitude (added to T_gas)"),
    ParamSpec("zT", 8.0, "", lower=0.0, doc="heating step redshift"),
    ParamSpec("dzT", 4.0, "", doc="heating step width", **_POS),
    ParamSpec("x0", 1.0, "", lower=0.0, upper=1.0, doc="final ionized fraction"),
    ParamSpec("zx", 10.0, "", lower=0.0, doc="reionization step redshift"),
    ParamSpec("dzx", 2.0, "", doc="reionization step width", **_POS),
)
"""The nine physical parameters with ARES's defaults."""

NUISANCE_PARAMS = (
    ParamSpec("s_T", 1.0, "", doc="amplitude scale of delta T_b", **_POS),
    ParamSpec("b_T", 0.0, "mK", doc="offset of delta T_b"),
    ParamSpec("s_nu", 1.0, "", doc="frequency scale (nu -> s_nu nu + b_nu)", **_POS),
    ParamSpec("b_nu", 0.0, "MHz", doc="frequency shift"),
)
"""Optional nuisance parameters (``TanhModel(nuisance=True)``)."""

NU_MIN_MHZ = NU21_MHZ / (1.0 + Z_START)
"""Lowest intrinsic frequency the dark-ages table covers (z = 1700), MHz."""


def step(z: FloatArray, z0: FloatArray, dz: FloatArray) -> FloatArray:
    """S(z; z0, dz) = [1 + tanh((z0 - z)/dz)] / 2: 0 at high z, 1 at low z."""
    return 0.5 * (1.0 + np.tanh((z0 - z) / dz))


def _check_intrinsic(nu: FloatArray) -> None:
    if not (np.all(nu >= NU_MIN_MHZ) and np.all(nu <= NU21_MHZ)):
        bad = nu[(nu < NU_MIN_MHZ) | (nu > NU21_MHZ)].ravel()[0]
        raise ConfigError("freq_mhz", float(bad),
                          f"(relabelled) frequencies in [{NU_MIN_MHZ:.4g}, {NU21_MHZ:.6g}] MHz "
                          "for the tanh model (z in [0, 1700])")


def _kappa_tables() -> tuple[FloatArray, NDArray[np.complex128], FloatArray]:
    """Both collision-rate tables on the union of their temperature grids.

    Each rate is resampled on the union grid with np.interp (so it is held constant beyond its
    own table ends); as both are piecewise linear with knots on that grid, one interpolation
    of ``kappa_HH + 1j kappa_eH`` reproduces both interpolants, clamping included.

    Returns
    -------
    t_k : ndarray, shape (N,)
        Union temperature grid, K.
    rates : ndarray of complex, shape (N,)
        kappa_HH + 1j kappa_eH, cm^3 s^-1.
    table : ndarray, shape (5, N)
        The compiled kernel's table: rows T, kappa_HH, kappa_eH and their slopes per
        interval (the last column of the slopes is 0 and unused).
    """
    both = np.sort(np.concatenate([KAPPA_HH_T, KAPPA_EH_T]))
    t_k = both[np.concatenate([[True], both[1:] != both[:-1]])]  # union1d: no numpy.ma import
    hh = np.interp(t_k, KAPPA_HH_T, KAPPA_HH)
    eh = np.interp(t_k, KAPPA_EH_T, KAPPA_EH)
    slopes = np.zeros((2, t_k.size))
    slopes[:, :-1] = np.diff(np.stack([hh, eh]), axis=1) / np.diff(t_k)
    table = np.ascontiguousarray(np.vstack([t_k, hh, eh, slopes]))
    return t_k, hh + 1j * eh, table


_KAPPA_T, _KAPPA_C, _KAPPA_TABLE = _kappa_tables()
_CLIP = np.array(700.0)  # largest exponent of the steps (S < 1e-304 beyond)
_ONE = np.array(1.0)


class _Grid:
    """Theta-independent quantities on one frequency grid (arrays broadcastable to (B, F)).

    ``packed`` holds, C-contiguous with shape (7, n_freq), the rows the compiled kernel reads:
    z, T_gas, a_hh, a_eh, c_alpha, amp, amp T_gamma.
    """

    __slots__ = ("z", "zaug", "off3", "tg", "tgas", "a_hh", "a_eh", "a_c", "c_alpha", "amp",
                 "amp_tg", "packed")

    def __init__(self, nu: FloatArray, cosmo: Cosmology) -> None:
        _check_intrinsic(nu)
        hist = dark_ages_history(cosmo)
        z = freq_to_z(nu)
        self.z = z
        self.zaug = np.stack([z, np.ones_like(z)])  # (2, F): [k, c] @ zaug = k z + c
        self.tg = cosmo.T_gamma(z)
        self.tgas = hist.T_gas(z)
        # added to the three steps: J_alpha + 0, T_K = step + T_gas, 1 - x_i = 1 - step
        self.off3 = np.stack([np.zeros_like(z), self.tgas, np.ones_like(z)])
        # x_c = a_hh kappa_HH(T_K) + a_eh kappa_eH(T_K)  (x_HII = 0, n_e = x_e,rec n_H)
        self.a_hh = (collisional_coupling(z, 1.0, cosmo.n_H(z), 0.0, cosmo)
                     / np.interp(1.0, KAPPA_HH_T, KAPPA_HH))
        self.a_eh = self.a_hh * hist.x_e(z)
        self.a_c = self.a_hh - 1j * self.a_eh  # x_c = Re[a_c (kappa_HH + 1j kappa_eH)]
        # x_alpha = c_alpha * J0 S_J  (J0 in J21)
        self.c_alpha = lya_coupling_constant(cosmo) * J21_PHOTON / (1.0 + z)
        self.amp = saturated_amplitude(z, cosmo)
        self.amp_tg = self.amp * self.tg
        self.packed = np.ascontiguousarray(np.stack(
            [z, self.tgas, self.a_hh, self.a_eh, self.c_alpha, self.amp, self.amp_tg]),
            dtype=np.float64)


def _dtb_on_grid(g: _Grid, theta: FloatArray) -> FloatArray:
    """delta T_b (mK), shape (n_batch, n_freq), of the nine physical parameters.

    The three steps are evaluated together as amp / (1 + exp(min(k z + c, 700))) with
    k = 2/dz and c = -z0 k, which equals amp [1 + tanh((z0 - z)/dz)] / 2 (S < 1e-304 where
    the exponent is clipped) and is cheaper than tanh.
    """
    v = theta[:, :9].reshape(-1, 3, 3)  # rows: (J0, zJ, dzJ), (T0, zT, dzT), (x0, zx, dzx)
    k = 2.0 / v[:, :, 2:3]
    arg = g.z * k
    arg -= v[:, :, 1:2] * k
    np.minimum(arg, _CLIP, out=arg)
    np.exp(arg, out=arg)
    arg += 1.0
    s = v[:, :, 0:1] / arg  # J_alpha [J21], T_K step [K], x_i
    t_k = s[:, 1] + g.tgas
    x_c = (g.a_c * np.interp(t_k.ravel(), _KAPPA_T, _KAPPA_C).reshape(t_k.shape)).real
    x_tot = x_c + g.c_alpha * s[:, 0]
    # amp (1 - T_gamma/T_K) (1 - x_i) x_tot / (1 + x_tot)
    return (g.amp - g.amp_tg / t_k) * (1.0 - s[:, 2]) * (x_tot / (1.0 + x_tot))


def _dtb_single(g: _Grid, theta: FloatArray) -> FloatArray:
    """delta T_b (mK), shape (n_freq,), for one parameter vector ``theta`` (n_param,).

    The same algebra as :func:`_dtb_on_grid`, written with as few array operations as possible
    (each costs ~1-2 us at 61 channels): the exponents of the three steps come from one
    (3, 2) @ (2, F) product, the offsets T_gas (in T_K) and 1 (in 1 - x_i) from one addition,
    and both collision rates from one complex interpolation. Constants are 0-d arrays, which
    numpy combines faster than Python floats.
    """
    j0, zj, dzj, t0, zt, dzt, x0, zx, dzx = theta[:9].tolist()
    if not (dzj > 0.0 and dzt > 0.0 and dzx > 0.0):  # unchecked input: numpy's inf / nan
        return _dtb_on_grid(g, theta[None, :])[0]
    kj, kt, kx = 2.0 / dzj, 2.0 / dzt, 2.0 / dzx
    e = np.dot(np.array([kj, -zj * kj, kt, -zt * kt, kx, -zx * kx]).reshape(3, 2), g.zaug)
    np.minimum(e, _CLIP, out=e)
    np.exp(e, out=e)
    np.add(e, _ONE, out=e)
    s = np.divide(np.array([[j0], [t0], [-x0]]), e, out=e)
    s += g.off3  # J_alpha [J21], T_K [K], 1 - x_i
    t_k = s[1]
    x_tot = (g.a_c * np.interp(t_k, _KAPPA_T, _KAPPA_C)).real + g.c_alpha * s[0]
    return (g.amp - g.amp_tg / t_k) * s[2] * (x_tot / np.add(x_tot, _ONE))


def _dtb_numpy(g: _Grid, theta: FloatArray) -> FloatArray:
    """numpy kernel, theta (n_batch, n_param) -> (n_batch, n_freq) mK."""
    if theta.shape[0] == 1:  # the 1-D path: fewer broadcast dimensions, faster
        return _dtb_single(g, theta[0])[None, :]
    return _dtb_on_grid(g, theta)


def _dtb_c(g: _Grid, theta: FloatArray) -> FloatArray:
    """Compiled kernel, theta (n_batch, n_param) float64 -> (n_batch, n_freq) mK."""
    out = np.empty((theta.shape[0], g.z.size))
    _tanh_c.dtb(g.packed, _KAPPA_TABLE, theta, out)  # type: ignore[union-attr]
    return out


def _resolve_kernel(kernel: str | None) -> str:
    """The kernel a model uses: ``kernel``, else :data:`KERNEL`; 'c' needs the extension."""
    return resolve_kernel(kernel, KERNEL, _tanh_c, "signal.kernel", "eorinfer.signal._tanh_c")


class TanhModel(SignalModel):
    """The tanh model with ARES's defaults (see the module docstring for the equations).

    Parameters
    ----------
    nuisance : bool
        Add ``s_T``, ``b_T`` (mK), ``s_nu``, ``b_nu`` (MHz) after the nine physical parameters.
    cosmology : Cosmology, optional
        Background cosmology (default: ARES 'user' values).
    kernel : {"c", "numpy"}, optional
        Evaluation kernel; None takes :data:`KERNEL` ("c" when the compiled extension is
        built, unless ``EORINFER_PURE_PYTHON=1``). Both give the same numbers (to ~1e-14).

    Notes
    -----
    ``theta`` order: J0 [J21], zJ, dzJ, T0 [K], zT, dzT, x0, zx, dzx (+ s_T, b_T, s_nu, b_nu).
    """

    name = "tanh"

    def __init__(self, nuisance: bool = False, cosmology: Cosmology | None = None,
                 kernel: str | None = None) -> None:
        self.nuisance = bool(nuisance)
        self.cosmology = DEFAULT_COSMOLOGY if cosmology is None else cosmology
        self.params = TANH_PARAMS + (NUISANCE_PARAMS if self.nuisance else ())
        self.kernel = _resolve_kernel(kernel)
        self._kern = _dtb_c if self.kernel == "c" else _dtb_numpy
        self._cache: dict[bytes, _Grid] = {}

    @property
    def table_sources(self) -> dict[str, str]:
        """Which recipe the dark-ages table (T_gas, x_e) came from.

        ``{"dark_ages": "camb"}`` (CAMB/Recfast, shipped for the default cosmology) or
        ``{"dark_ages": "builtin"}`` (the no-camb fallback).
        """
        return {"dark_ages": dark_ages_history(self.cosmology).source}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a pickle made where the extension is built may be loaded where it is not
        kernel = state.get("kernel", KERNEL)
        if kernel == "c" and _tanh_c is None:
            kernel = "numpy"
        state["kernel"] = kernel
        state["_kern"] = _dtb_c if kernel == "c" else _dtb_numpy
        self.__dict__.update(state)

    def _grid(self, freq_mhz: FloatArray) -> _Grid:
        key = freq_mhz.tobytes()
        g = self._cache.get(key)
        if g is None:
            if len(self._cache) >= 16:
                self._cache.clear()
            g = self._cache[key] = _Grid(freq_mhz, self.cosmology)
        return g

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        if not self.nuisance:
            return self._kern(self._grid(freq_mhz), theta)
        s_t, b_t, s_nu, b_nu = (theta[:, i : i + 1] for i in range(9, 13))
        if np.all(s_nu == 1.0) and np.all(b_nu == 0.0):
            dtb = self._kern(self._grid(freq_mhz), theta)
        else:
            nu = s_nu * freq_mhz[None, :] + b_nu
            dtb = np.empty_like(nu)
            for i in range(theta.shape[0]):
                dtb[i] = self._kern(_Grid(nu[i], self.cosmology), theta[i : i + 1])[0]
        return s_t * dtb + b_t

    def dtb_adder(self, freq_mhz: FloatArray) -> Callable[[FloatArray, FloatArray, float], None]:
        """An unchecked ``add(out, theta, scale)``: ``out += scale * delta T_b`` on a fixed grid.

        For hot loops whose inputs are already validated (the sky model of the likelihood):
        the frequency grid is checked and its cached quantities are bound once here.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Observed frequencies in MHz.

        Returns
        -------
        callable
            ``add(out, theta, scale)`` with ``theta`` float64 of shape (n_param,) or
            (n_batch, n_param) and ``out`` a C-contiguous float64 array of shape (n_freq,) or
            (n_batch, n_freq), updated in place (units of ``out``: ``scale`` mK). It pickles
            (as this model's ``dtb_adder(freq_mhz)``) for process pools.
        """
        freq = np.asarray(freq_mhz, dtype=float)
        self._check_freq(freq)
        return _TanhAdder(self, freq)

    def loglike_kernel(self, freq_mhz: FloatArray) -> tuple[Callable[..., float], tuple] | None:
        """The compiled fused Gaussian ln L (:mod:`eorinfer.signal.fused`), or None.

        None with the numpy kernel or the nuisance parameters.
        """
        fn = getattr(_tanh_c, "loglike_fg", None)  # None in an extension built before it
        if self.kernel != "c" or self.nuisance or fn is None:
            return None
        freq = np.asarray(freq_mhz, dtype=float)
        self._check_freq(freq)
        return fn, (self._grid(freq).packed, _KAPPA_TABLE)

    def tau_e(self, theta: FloatArray) -> float:
        """Thomson optical depth of the tanh ionization history.

        tau_e = c sigma_T int_0^60 n_e(z) dz / [(1+z) H(z)] with
        n_e = x_i(z) n_H(z) (1 + y) (helium singly ionized with hydrogen) plus y n_H for
        z < 3 (helium doubly ionized); the residual recombination-era x_e is not included.
        """
        th = np.asarray(theta, dtype=float)
        z = np.linspace(0.0, 60.0, 12001)
        c = self.cosmology
        x_i = th[6] * step(z, th[7], th[8])
        n_e = c.n_H(z) * (x_i * (1.0 + c.y_he) + np.where(z < 3.0, c.y_he, 0.0))
        integrand = C_LIGHT * SIGMA_T * n_e / ((1.0 + z) * c.hubble(z))
        return float(np.trapezoid(integrand, z))

    def histories(self, theta: FloatArray) -> dict[str, FloatArray]:
        """J_alpha [J21], T_K, T_S, T_gamma, T_gas [K], Q (= x_i) and x_e (residual) vs z."""
        th = np.asarray(theta, dtype=float)
        z = np.linspace(5.0, 60.0, 1101)
        c = self.cosmology
        hist = dark_ages_history(c)
        j_a = th[0] * step(z, th[1], th[2])
        t_gas = hist.T_gas(z)
        t_k = th[3] * step(z, th[4], th[5]) + t_gas
        x_e = hist.x_e(z)
        q = th[6] * step(z, th[7], th[8])
        t_s, _ = delta_tb(z, t_k, j_a * J21_PHOTON, x_HII=0.0, x_e=x_e, x_ion=q, cosmo=c)
        return {"z": z, "J_alpha": j_a, "T_K": t_k, "T_S": t_s, "T_gamma": c.T_gamma(z),
                "T_gas": t_gas, "Q": q, "x_e": x_e}


class _TanhAdder:
    """``add(out, theta, scale)`` of :meth:`TanhModel.dtb_adder` (picklable)."""

    __slots__ = ("model", "freq", "_grid", "_packed", "_c")

    def __init__(self, model: TanhModel, freq: FloatArray) -> None:
        self.model = model
        self.freq = freq
        self._grid = None if model.nuisance else model._grid(freq)
        self._packed = None if self._grid is None else self._grid.packed
        use_c = model.kernel == "c" and self._grid is not None
        self._c = _tanh_c.dtb if use_c else None  # type: ignore[union-attr]

    def __call__(self, out: FloatArray, theta: FloatArray, scale: float) -> None:
        """out += scale * delta T_b(theta); shapes as in :meth:`TanhModel.dtb_adder`."""
        if self._c is not None:
            self._c(self._packed, _KAPPA_TABLE, theta, out, scale, True)
        elif self._grid is None:  # nuisance parameters: the general path
            out += scale * self.model._dtb(self.freq, theta.reshape(-1, theta.shape[-1])
                                           ).reshape(out.shape)
        elif theta.ndim == 1:
            out += scale * _dtb_single(self._grid, theta)
        else:
            out += scale * _dtb_numpy(self._grid, theta)

    def __reduce__(self) -> tuple[Any, tuple[FloatArray]]:
        return (self.model.dtb_adder, (self.freq,))


def tanh_reference(freq_mhz: FloatArray, theta: FloatArray | Mapping[str, float],
                   cosmology: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Straightforward tanh model: one channel at a time through :func:`spin.delta_tb`.

    No caching and no algebraic shortcuts; the dark-ages table itself comes from the
    (cached) :func:`dark_ages_history`. For tests and benchmarks of :class:`TanhModel`.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    theta : ndarray, shape (9,) or (13,), or mapping
        Parameters (nuisance ones optional; a mapping takes defaults for missing names).
    cosmology : Cosmology

    Returns
    -------
    ndarray, shape (n_freq,)
        delta T_b in mK.
    """
    specs = TANH_PARAMS + NUISANCE_PARAMS
    if isinstance(theta, Mapping):
        p = {s.name: float(theta.get(s.name, s.default)) for s in specs}
    else:
        p = {s.name: s.default for s in specs}
        p.update(zip((s.name for s in specs), (float(v) for v in theta)))
    hist = dark_ages_history(cosmology)
    out = []
    for nu_obs in np.asarray(freq_mhz, dtype=float):
        nu = p["s_nu"] * nu_obs + p["b_nu"]
        z = NU21_MHZ / nu - 1.0
        j_alpha = p["J0"] * 0.5 * (1.0 + np.tanh((p["zJ"] - z) / p["dzJ"]))
        t_k = p["T0"] * 0.5 * (1.0 + np.tanh((p["zT"] - z) / p["dzT"])) + float(hist.T_gas(z))
        x_i = p["x0"] * 0.5 * (1.0 + np.tanh((p["zx"] - z) / p["dzx"]))
        _, dtb = delta_tb(z, t_k, j_alpha * J21_PHOTON, x_HII=0.0, x_e=float(hist.x_e(z)),
                          x_ion=x_i, cosmo=cosmology)
        out.append(p["s_T"] * float(dtb) + p["b_T"])
    return np.array(out)
