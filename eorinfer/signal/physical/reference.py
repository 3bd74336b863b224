"""The ``reference`` method of the physical model: solve_ivp on the continuous equations.

``scipy.integrate.solve_ivp`` (LSODA, rtol = 1e-8) in s = ln(1 + z), with the source terms
evaluated at every requested z and the same right-hand side as the fast integrator
(:func:`eorinfer.signal.physical.solver._coefficients` on Python floats). For cross-checks of
:func:`~eorinfer.signal.physical.solver.integrate_fast` only (seconds per vector).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.physical.conventions import Convention
from eorinfer.signal.physical.solver import (
    State,
    _coefficients,
    _Scalar,
    bubble_recombination_rate,
    initial_state,
)
from eorinfer.signal.physical.sources import SourceModel

_Rhs = Callable[[float, FloatArray, tuple[bool, bool]], list[float]]


def _rhs(conv: Convention, cosmo: Cosmology, sources: SourceModel, xi: FloatArray,
         delta: float) -> _Rhs:
    """d(Q, x_HII, T_K)/ds with Q and/or x_HII frozen at their caps (``frozen``)."""
    xi2 = np.asarray(xi, dtype=float)[None, :]
    cap_q = conv.q_max

    def rhs(s: float, y: FloatArray, frozen: tuple[bool, bool]) -> list[float]:
        z = math.expm1(s)
        qv, xv, tv = min(max(y[0], 0.0), cap_q), min(max(y[1], 0.0), 1.0), max(y[2], 1e-3)
        r = sources.rates(np.array([z]), xi2)
        c = _coefficients(_Scalar, conv, cosmo.y_he, delta, float(cosmo.hubble(z)),
                          float(cosmo.n_H(z)), float(cosmo.T_gamma(z)),
                          float(cosmo.compton_rate(z)),
                          float(bubble_recombination_rate(conv, cosmo, z)),
                          float(r.ion_x[0, 0]), float(r.heat_x[0, 0]), float(r.k_cgm[0, 0]),
                          xv, tv)
        dq = 0.0 if frozen[0] else c[0] - c[1] * qv
        dx = 0.0 if frozen[1] else c[2] - c[3] * xv
        dtemp = c[4] - c[5] * tv
        if conv.matter_only_time:
            dtds = -1.0 / (cosmo.H0 * math.sqrt(cosmo.omega_m) * math.exp(1.5 * s))
        else:
            dtds = -1.0 / float(cosmo.hubble(z))
        return [dq * dtds, dx * dtds, dtemp * dtds]

    return rhs


def _solve_capped(rhs: _Rhs, s_out: FloatArray, y0: list[float], caps: tuple[float, float],
                  rtol: float) -> FloatArray:
    """LSODA to each s_out; when Q or x_HII reaches its cap, restart with it frozen there.

    A clipped right-hand side would stall LSODA at the discontinuity, hence the terminal
    events and restarts. Returns y at s_out, shape (3, n).
    """
    from scipy.integrate import solve_ivp  # lazy: the fast method does not need scipy

    def make_event(i: int):  # noqa: ANN202 - solve_ivp event
        def hit_cap(s: float, y: FloatArray, frozen: tuple[bool, bool]) -> float:
            return 1.0 if frozen[i] else y[i] - caps[i]

        hit_cap.terminal = True  # type: ignore[attr-defined]
        return hit_cap

    events = [make_event(0), make_event(1)]
    opts = {"method": "LSODA", "rtol": rtol, "atol": [1e-14, 1e-14, 1e-10]}
    frozen = [False, False]
    s_start, y_start, todo, ys = s_out[0], y0, s_out, []
    while True:
        sol = solve_ivp(rhs, (s_start, todo[-1]), y_start, t_eval=todo, events=events,
                        args=(tuple(frozen),), **opts)
        if not sol.success:  # pragma: no cover
            raise RuntimeError(f"reference integration failed: {sol.message}")
        ys.append(sol.y)
        todo = todo[sol.t.size:]
        if sol.status != 1 or todo.size == 0:
            return np.concatenate(ys, axis=1)
        i_ev = next(i for i, ev in enumerate(sol.t_events) if len(ev))
        frozen[i_ev] = True
        s_start = float(sol.t_events[i_ev][0])
        y_start = sol.y_events[i_ev][0].copy()
        y_start[i_ev] = caps[i_ev]


def integrate_reference(conv: Convention, cosmo: Cosmology, sources: SourceModel,
                        xi: FloatArray, z_out: FloatArray, t_k0: float, x_e0: float,
                        rtol: float = 1e-8) -> State:
    """solve_ivp (LSODA) integration of one parameter vector, output at ``z_out`` (decreasing).

    Parameters
    ----------
    conv, cosmo, sources
        As for the fast method.
    xi : ndarray, shape (4,)
        (T_min, xi_LW, xi_X, xi_UV).
    z_out : ndarray, shape (n_z,)
        Output redshifts, decreasing, starting at z_i.
    t_k0, x_e0 : float
        Initial T_K [K] and x_e at z_out[0].
    rtol : float

    Returns
    -------
    State
        Arrays of shape (n_z, 1).
    """
    q0, x0, tk0, delta = initial_state(conv, cosmo.y_he, t_k0, x_e0)
    s_out = np.log1p(np.asarray(z_out, dtype=float))
    yy = _solve_capped(_rhs(conv, cosmo, sources, xi, delta), s_out, [q0, x0, tk0],
                       (conv.q_max, 1.0), rtol)
    q, x, t = (yy[i][:, None] for i in range(3))
    q = np.clip(q, 0.0, conv.q_max)
    x = np.clip(x, 0.0, 1.0)
    return State(z=np.asarray(z_out, float), Q=q, x_HII=x, x_e=x + delta, T_K=t)
