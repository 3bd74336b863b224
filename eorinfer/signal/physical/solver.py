"""Integrators of the two-zone ODE (bubbles Q; bulk IGM x_HII, x_e, T_K).

Two methods share one set of equations (SIGNAL_MODEL.md section 6):

``fast``
    A fixed grid uniform in ln(1+z) from z_i to z_f. Each equation is written as
    dy/dt = a - b y with a, b functions of z and the state; a step advances y exactly for
    frozen (a, b) (an exponential integrator, unconditionally stable, so the Compton and
    Ly-alpha cooling stiffness costs nothing) and uses the trapezoidal average of (a, b)
    from the start of the step and an exponential-Euler predictor (second order).
    The same kernel runs on Python floats (one parameter vector: no numpy call overhead)
    or on numpy arrays over a batch. The optional compiled extension
    ``eorinfer.signal.physical._physical_c`` (``_physical_c.c``, built by setup.py when a C
    compiler is present) runs the Python-float arithmetic vector by vector, for one vector
    or a batch (four vectors interleaved, so that their libm calls overlap in the
    processor): the same numbers as the Python-float path to the last bits of libm, and each
    vector's steps halved on its own (the numpy batch halves a step for the whole batch when
    one vector needs it, so it agrees with the one-vector path to the integrator's
    tolerance, not to rounding).
``reference``
    ``scipy.integrate.solve_ivp`` (LSODA, rtol = 1e-8) on the continuous equations, with
    the source terms evaluated at every requested z. For cross-checks only; in
    :mod:`eorinfer.signal.physical.reference`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal.cosmology import E_HI_EV, K_BOLTZ, Cosmology
from eorinfer.signal.physical.conventions import Convention
from eorinfer.signal.physical.rates import alpha_a, alpha_b
from eorinfer.signal.physical.sources import E_X_EV, SourceRates
from eorinfer.utils.kernels import default_kernel, optional_extension
from eorinfer.utils.kernels import resolve_kernel as _resolve

_physical_c = optional_extension("eorinfer.signal.physical._physical_c")  # setup.py

C_AVAILABLE: bool = _physical_c is not None
"""Whether the compiled integrator ``eorinfer.signal.physical._physical_c`` is importable."""

KERNEL: str = default_kernel(_physical_c)
"""Default kernel of :func:`integrate_fast`: "c" when built, "numpy" without it or when the
environment sets ``EORINFER_PURE_PYTHON=1`` (read at import)."""

T_BUBBLE = 1.0e4  # K
Q_INITIAL = 1.0e-8
_TWO_THIRDS_K = 2.0 / (3.0 * K_BOLTZ)
_SEC_FAC = (E_X_EV - E_HI_EV) / E_HI_EV  # secondary ionisations per unit f_ion
_NION_ARES = (1.0 + 0.3908) * _SEC_FAC  # 49.7 ionisations per 500 eV photon
_FHEAT_ARES = 0.15
_T_HOT = 2000.0  # K: collisional ionisation and cooling are evaluated above this
_LN10 = math.log(10.0)  # the C kernel's LN10
SUBSTEP_TOL = 0.01  # local-error estimate above which a step is halved
MAX_DEPTH = 8


@dataclass(frozen=True)
class Grid:
    """Integration grid and the cosmology-only quantities on it.

    Attributes
    ----------
    z : ndarray, shape (n + 1,)
        Node redshifts, decreasing from z_i to z_f, uniform in ln(1+z).
    dt : ndarray, shape (n,)
        Proper time elapsed in each step, s.
    hub, n_h, t_gamma, compton, r_bubble : ndarray, shape (n + 1,)
        H(z) [s^-1], n_H [cm^-3], T_gamma [K], Compton prefactor [s^-1] and bubble
        recombination rate per unit Q [s^-1] at the nodes.
    """

    z: FloatArray
    dt: FloatArray
    hub: FloatArray
    n_h: FloatArray
    t_gamma: FloatArray
    compton: FloatArray
    r_bubble: FloatArray


def _time_between(cosmo: Cosmology, z0: FloatArray, z1: FloatArray, matter_only: bool
                  ) -> FloatArray:
    """Proper time from z0 to z1 < z0, s."""
    if matter_only:  # ARES's chemistry clock: Lambda ignored
        t = lambda z: 2.0 / (3.0 * cosmo.H0 * math.sqrt(cosmo.omega_m)) * (1.0 + z) ** -1.5  # noqa: E731
        return t(z1) - t(z0)
    s0, s1 = np.log1p(z0), np.log1p(z1)
    sm = 0.5 * (s0 + s1)
    inv_h = [1.0 / cosmo.hubble(np.expm1(s)) for s in (s0, sm, s1)]
    return (s0 - s1) / 6.0 * (inv_h[0] + 4.0 * inv_h[1] + inv_h[2])


def time_between(cosmo: Cosmology, conv: Convention, z0: FloatArray, z1: FloatArray
                 ) -> FloatArray:
    """Proper time from z0 to z1 < z0 with the convention's clock, s."""
    return _time_between(cosmo, np.asarray(z0, float), np.asarray(z1, float),
                         conv.matter_only_time)


def bubble_recombination_rate(conv: Convention, cosmo: Cosmology, z: FloatArray
                              ) -> FloatArray:
    """Recombination rate in the bubbles per unit Q, s^-1 (T = 1e4 K, clumping 1)."""
    n_h = cosmo.n_H(z)
    if conv.bubble_case_b:
        return float(alpha_b(T_BUBBLE)) * (1.0 + cosmo.y_he) * n_h
    return float(alpha_a(T_BUBBLE)) * n_h


def bubble_step(conv: Convention, q0: FloatArray, k0: FloatArray, r0: FloatArray,
                k1: FloatArray, r1: FloatArray, dt: FloatArray) -> FloatArray:
    """Advance Q over dt with the trapezoidal (a, b) of the two ends (the fast scheme's step).

    Used to read Q between grid nodes exactly as the integrator would, so the kink where
    the bubbles fill up (Q reaches q_max) is not smeared by linear interpolation.
    """
    b0 = k0 + r0 if conv.bubble_neutral else r0
    b1 = k1 + r1 if conv.bubble_neutral else r1
    q = _Array.step(q0, 0.5 * (k0 + k1), 0.5 * (b0 + b1), dt)
    return np.clip(q, 0.0, conv.q_max)


@lru_cache(maxsize=64)
def build_grid(cosmo: Cosmology, conv: Convention, z_i: float = 60.0, z_f: float = 5.0,
               n_steps: int = 400) -> Grid:
    """The integration grid (cached per cosmology, convention and resolution)."""
    z = np.expm1(np.linspace(math.log1p(z_i), math.log1p(z_f), n_steps + 1))
    z[0], z[-1] = z_i, z_f
    dt = _time_between(cosmo, z[:-1], z[1:], conv.matter_only_time)
    n_h = cosmo.n_H(z)
    r_bub = bubble_recombination_rate(conv, cosmo, z)
    for arr in (z, dt):
        arr.setflags(write=False)
    return Grid(z=z, dt=dt, hub=cosmo.hubble(z), n_h=n_h, t_gamma=cosmo.T_gamma(z),
                compton=cosmo.compton_rate(z), r_bubble=r_bub)


# --- the kernel, generic over float / ndarray ------------------------------------------------
class _Scalar:
    exp = staticmethod(math.exp)
    log = staticmethod(math.log)
    sqrt = staticmethod(math.sqrt)

    maxabs = staticmethod(abs)

    @staticmethod
    def hot(T: float) -> bool:
        return T > _T_HOT

    @staticmethod
    def clip(v: float, lo: float, hi: float) -> float:
        return lo if v < lo else (hi if v > hi else v)

    @staticmethod
    def step(y: float, a: float, b: float, dt: float) -> float:
        u = b * dt
        if abs(u) < 1e-8:
            return y + (a - b * y) * dt
        e = math.exp(-u)
        return y * e + a * (1.0 - e) / b


class _Array:
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    sqrt = staticmethod(np.sqrt)
    clip = staticmethod(np.clip)

    @staticmethod
    def hot(T: FloatArray) -> bool:
        return bool(np.any(T > _T_HOT))

    @staticmethod
    def maxabs(v: FloatArray) -> float:
        return float(np.max(np.abs(v)))

    @staticmethod
    def step(y: FloatArray, a: FloatArray, b: FloatArray, dt: float) -> FloatArray:
        u = b * dt
        small = np.abs(u) < 1e-8
        e = np.exp(-u)
        safe_b = np.where(small, 1.0, b)
        return np.where(small, y + (a - b * y) * dt, y * e + a * (1.0 - e) / safe_b)


def _coefficients(ops: Any, conv: Convention, y_he: float, delta: Any, hub: float, nh: float,
                  tg: float, c0: float, rq: float, ion: Any, heat: Any, kq: Any,
                  x: Any, T: Any) -> tuple[Any, Any, Any, Any, Any, Any]:
    """(a, b) of dQ/dt, dx/dt and dT/dt = a - b y at one node for the state (x, T)."""
    xe = x + delta
    ne = nh * xe
    sqt = ops.sqrt(T)
    lt4 = ops.log(T * 1e-4)  # alpha and the hot terms' powers of T from one log
    alpha = 2.6e-13 * ops.exp(-0.85 * lt4)
    hot = ops.hot(T)
    if hot:
        sq5 = 1.0 + ops.sqrt(T * 1e-5)
        beta = 5.85e-11 * sqt / sq5 * ops.exp(-1.578e5 / T)
    else:  # below 2000 K collisional ionisation and cooling are < 1e-30 of the other terms
        beta = 0.0
    if conv.fixed_deposition:
        g = ion * _NION_ARES
        fh = _FHEAT_ARES
    else:
        lnx = ops.log(ops.clip(xe, 1e-4, 1.0))  # xx^0.4092, xx^0.2663 share one log
        g = ion * (1.0 + 0.3908 * (1.0 - ops.exp(0.4092 * lnx)) ** 1.7592 * _SEC_FAC)
        fh = 0.9971 * (1.0 - (1.0 - ops.exp(0.2663 * lnx)) ** 1.3163)
    a_x = g + beta * ne
    b_x = (beta + alpha) * ne
    dxdt = a_x - b_x * x
    ntf = (1.0 + y_he + xe) if conv.helium_particles else (1.0 + xe)
    comp = c0 * xe / ntf
    b_t = 2.0 * hub + comp + dxdt / ntf
    if hot:
        zeta = 1.27e-21 * sqt / sq5 * ops.exp(-1.58e5 / T)
        psi = 7.5e-19 / sq5 * ops.exp(-1.18e5 / T)
        eta = 6.5e-27 * sqt * ops.exp(-0.2 * (lt4 + _LN10)) / (
            1.0 + ops.exp(0.7 * (lt4 - 2.0 * _LN10)))
        cool = _TWO_THIRDS_K * xe * ((1.0 - x) * (zeta + psi) + x * eta) * nh / ntf  # K/s
        b_t = b_t + cool / T
    a_t = comp * tg + heat * fh / ntf
    b_q = kq + rq if conv.bubble_neutral else rq
    return kq, b_q, a_x, b_x, a_t, b_t


def _advance(ops: Any, conv: Convention, y_he: float, delta: Any, node_a: tuple,
             node_b: tuple, c_a: tuple, state: tuple, h: float, depth: int
             ) -> tuple[tuple, tuple]:
    """One predictor-corrector step from node a to b; halves itself where it is not resolved.

    The predictor (exponential Euler with the coefficients at a) and the corrector
    (trapezoidal coefficients) differ by the local error of the first-order step. Where it
    exceeds :data:`SUBSTEP_TOL` (in practice only where collisional ionisation and Ly-alpha
    cooling couple x and T_K stiffly near 1e4 K), the step is split in two, with the node
    quantities interpolated linearly, down to 2^-:data:`MAX_DEPTH` of a grid step.
    """
    step, clip = ops.step, ops.clip
    Q, x, T = state
    aq, bq, ax, bx, at, bt = c_a
    xp = clip(step(x, ax, bx, h), 0.0, 1.0)
    tp = step(T, at, bt, h)
    c1 = _coefficients(ops, conv, y_he, delta, *node_b, xp, tp)
    xn = clip(step(x, 0.5 * (ax + c1[2]), 0.5 * (bx + c1[3]), h), 0.0, 1.0)
    tn = step(T, 0.5 * (at + c1[4]), 0.5 * (bt + c1[5]), h)
    if depth < MAX_DEPTH:
        err = ops.maxabs((tn - tp) / tn) + ops.maxabs((xn - xp) / (xn + 1e-2))
        if err > SUBSTEP_TOL:
            node_m = tuple(0.5 * (u + v) for u, v in zip(node_a, node_b))
            mid, c_m = _advance(ops, conv, y_he, delta, node_a, node_m, c_a, state, 0.5 * h,
                                depth + 1)
            return _advance(ops, conv, y_he, delta, node_m, node_b, c_m, mid, 0.5 * h,
                            depth + 1)
    qn = clip(step(Q, 0.5 * (aq + c1[0]), 0.5 * (bq + c1[1]), h), 0.0, conv.q_max)
    # the end-of-step coefficients at the predictor differ from those at the corrected
    # state by O(h^2): reusing them for the next step keeps second order at half the cost
    return (qn, xn, tn), c1


def _expstep(y: float, a: float, b: float, h: float) -> float:
    """Scalar exact step of dy/dt = a - b y with frozen a, b (inlined twin of _Scalar.step)."""
    u = b * h
    if -1e-8 < u < 1e-8:
        return y + (a - b * y) * h
    e = math.exp(-u)
    return y * e + a * (1.0 - e) / b


def _advance_scalar(conv: Convention, y_he: float, delta: float, node_a: tuple,
                    node_b: tuple, c_a: tuple, state: tuple, h: float, depth: int
                    ) -> tuple[tuple, tuple]:
    """:func:`_advance` for Python floats with the clips and steps inlined (speed only)."""
    Q, x, T = state
    aq, bq, ax, bx, at, bt = c_a
    xp = _expstep(x, ax, bx, h)
    xp = 0.0 if xp < 0.0 else (1.0 if xp > 1.0 else xp)
    tp = _expstep(T, at, bt, h)
    c1 = _coefficients(_Scalar, conv, y_he, delta, *node_b, xp, tp)
    xn = _expstep(x, 0.5 * (ax + c1[2]), 0.5 * (bx + c1[3]), h)
    xn = 0.0 if xn < 0.0 else (1.0 if xn > 1.0 else xn)
    tn = _expstep(T, 0.5 * (at + c1[4]), 0.5 * (bt + c1[5]), h)
    if depth < MAX_DEPTH and abs((tn - tp) / tn) + abs((xn - xp) / (xn + 1e-2)) > SUBSTEP_TOL:
        node_m = tuple(0.5 * (u + v) for u, v in zip(node_a, node_b))
        mid, c_m = _advance_scalar(conv, y_he, delta, node_a, node_m, c_a, state, 0.5 * h,
                                   depth + 1)
        return _advance_scalar(conv, y_he, delta, node_m, node_b, c_m, mid, 0.5 * h,
                               depth + 1)
    qn = _expstep(Q, 0.5 * (aq + c1[0]), 0.5 * (bq + c1[1]), h)
    qn = 0.0 if qn < 0.0 else (conv.q_max if qn > conv.q_max else qn)
    return (qn, xn, tn), c1


def _integrate(ops: Any, conv: Convention, y_he: float, grid: Grid, src: Any,
               q0: Any, x0: Any, t0: Any, delta: Any) -> tuple[list, list, list]:
    """March the grid; ``src`` holds (ion, heat, k_cgm) per node (lists or arrays)."""
    ion, heat, kq = src
    dt = grid.dt.tolist()
    nodes = list(zip(grid.hub.tolist(), grid.n_h.tolist(), grid.t_gamma.tolist(),
                     grid.compton.tolist(), grid.r_bubble.tolist(), ion, heat, kq))
    state = (q0, x0, t0)
    qs, xs, ts = [q0], [x0], [t0]
    c_now = _coefficients(ops, conv, y_he, delta, *nodes[0], x0, t0)
    if ops is _Scalar:
        for j, h in enumerate(dt):
            state, c_now = _advance_scalar(conv, y_he, delta, nodes[j], nodes[j + 1], c_now,
                                           state, h, 0)
            qs.append(state[0])
            xs.append(state[1])
            ts.append(state[2])
        return qs, xs, ts
    for j, h in enumerate(dt):
        state, c_now = _advance(ops, conv, y_he, delta, nodes[j], nodes[j + 1], c_now,
                                state, h, 0)
        qs.append(state[0])
        xs.append(state[1])
        ts.append(state[2])
    return qs, xs, ts


@dataclass(frozen=True)
class State:
    """Two-zone state on the grid nodes, arrays of shape (n_z, n_batch).

    Attributes
    ----------
    z : ndarray, shape (n_z,)
    Q, x_HII, x_e, T_K : ndarray, shape (n_z, n_batch)
    k_cgm : ndarray, shape (n_z, n_batch), optional
        Bubble growth rate at the nodes, s^-1 (kept to read Q between nodes).
    """

    z: FloatArray
    Q: FloatArray
    x_HII: FloatArray
    x_e: FloatArray
    T_K: FloatArray
    k_cgm: FloatArray | None = None


def initial_state(conv: Convention, y_he: float, t_k0: float, x_e0: float
                  ) -> tuple[float, float, float, float]:
    """(Q, x_HII, T_K, x_e - x_HII) at z_i from the dark-ages values."""
    x_hii0 = x_e0 / (1.0 + y_he) if conv.xe_offset else x_e0
    return Q_INITIAL, x_hii0, t_k0, x_e0 - x_hii0


def resolve_kernel(kernel: str | None) -> str:
    """The kernel to use: ``kernel``, else :data:`KERNEL`; "c" needs the extension."""
    return _resolve(kernel, KERNEL, _physical_c, "signal.kernel",
                    "eorinfer.signal.physical._physical_c")


def _integrate_c(conv: Convention, y_he: float, grid: Grid, src: FloatArray, q0: float,
                 x0: float, t0: float, delta: float) -> FloatArray:
    """The compiled kernel on src (>= 3, n_batch, n_z) -> Q, x_HII, T_K (3, n_batch, n_z)."""
    out = np.empty((3,) + src.shape[1:])
    params = (q0, x0, t0, delta, y_he, conv.q_max, float(conv.fixed_deposition),
              float(conv.helium_particles), float(conv.bubble_neutral), _T_HOT,
              SUBSTEP_TOL, float(MAX_DEPTH), _NION_ARES, _FHEAT_ARES, _SEC_FAC,
              _TWO_THIRDS_K)
    _physical_c.integrate(_packed_nodes(grid), np.ascontiguousarray(grid.dt),  # type: ignore[union-attr]
                          np.ascontiguousarray(src[:3]), out, params)
    return out


def integrate_compiled(conv: Convention, cosmo: Cosmology, grid: Grid, node_src: FloatArray,
                       t_k0: float, x_e0: float) -> State:
    """:func:`integrate_fast` with the compiled kernel on vector-major source terms.

    Parameters
    ----------
    conv, cosmo, grid
        As for :func:`integrate_fast`.
    node_src : ndarray, shape (4, n_batch, n_z)
        ion_x, heat_x, k_cgm and dF/dt on the grid nodes
        (:meth:`~eorinfer.signal.physical.sources.SourceModel.node_rates_c`).
    t_k0, x_e0 : float
        Initial T_K [K] and x_e at z_i.

    Returns
    -------
    State
        Arrays of shape (n_z, n_batch) (transposed views of the kernel's output).
    """
    resolve_kernel("c")
    q0, x0, tk0, delta = initial_state(conv, cosmo.y_he, t_k0, x_e0)
    out = _integrate_c(conv, cosmo.y_he, grid, node_src, q0, x0, tk0, delta)
    return State(z=grid.z, Q=out[0].T, x_HII=out[1].T, x_e=out[1].T + delta, T_K=out[2].T,
                 k_cgm=node_src[2].T)


def _packed_nodes(grid: Grid) -> FloatArray:
    """(5, n + 1) rows hub, n_H, T_gamma, Compton, r_bubble for the compiled kernel."""
    return np.ascontiguousarray(np.stack([grid.hub, grid.n_h, grid.t_gamma, grid.compton,
                                          grid.r_bubble]), dtype=float)


def integrate_fast(conv: Convention, cosmo: Cosmology, grid: Grid, rates: SourceRates,
                   t_k0: float, x_e0: float, kernel: str | None = None) -> State:
    """Fixed-grid exponential integrator for a batch (rates arrays (n_z, n_batch)).

    Parameters
    ----------
    conv, cosmo, grid
        Convention, cosmology and integration grid (:func:`build_grid`).
    rates : SourceRates
        Source terms on the grid nodes, arrays of shape (n_z, n_batch).
    t_k0, x_e0 : float
        Initial T_K [K] and x_e at z_i.
    kernel : {"c", "numpy"}, optional
        The compiled kernel or the Python/numpy one (None: :data:`KERNEL`). "numpy" runs
        Python floats for one vector and numpy arrays for a batch.

    Returns
    -------
    State
    """
    q0, x0, tk0, delta = initial_state(conv, cosmo.y_he, t_k0, x_e0)
    nb = rates.ion_x.shape[1]
    if resolve_kernel(kernel) == "c":
        src = np.stack([rates.ion_x.T, rates.heat_x.T, rates.k_cgm.T])
        q, x, t = (v.T for v in _integrate_c(conv, cosmo.y_he, grid, src, q0, x0, tk0,
                                               delta))
    elif nb == 1:
        src = (rates.ion_x[:, 0].tolist(), rates.heat_x[:, 0].tolist(),
               rates.k_cgm[:, 0].tolist())
        qs, xs, ts = _integrate(_Scalar, conv, cosmo.y_he, grid, src, q0, x0, tk0, delta)
        q, x, t = (np.asarray(v, dtype=float)[:, None] for v in (qs, xs, ts))
    else:
        ones = np.ones(nb)
        src = (rates.ion_x, rates.heat_x, rates.k_cgm)
        qs, xs, ts = _integrate(_Array, conv, cosmo.y_he, grid, src, q0 * ones, x0 * ones,
                                tk0 * ones, delta)
        q, x, t = (np.asarray(v, dtype=float) for v in (qs, xs, ts))
    return State(z=grid.z, Q=q, x_HII=x, x_e=x + delta, T_K=t, k_cgm=rates.k_cgm)
