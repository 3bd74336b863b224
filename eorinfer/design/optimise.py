"""Deterministic weight optimisers: IDFT guess, amplitude least squares, Levenberg-Marquardt.

Three steps, each usable alone:

1. :func:`idft_guess` - the paper's initial guess, the inverse DFT of the amplitude target
   (element-compensated), w_a ~ sum_k Omega_k n_z,k A_k cos(phi_ka), normalised to w_ref = 1.
2. :func:`amplitude_lstsq` - linear least squares of |g| G_a against sqrt(P_hat g2z) G_a(z)
   (the amplitude form of the target; linear in w because both sides are).
3. :func:`solve_channel` - Levenberg-Marquardt on Eq. fobj itself (same residuals and
   normalisation as PSO, :mod:`eorinfer.design.objective`) with the analytic Jacobian,
   optionally with a penalty on the change of the beam from a neighbouring channel and a
   penalty on eta_max^2.

The joint fit over all channels (:func:`eorinfer.design.joint.solve_joint`) reuses the
residuals and the LM driver of this module.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.design.exact_noise import EFFICIENCY_RTOL
from eorinfer.design.layouts import Layout
from eorinfer.design.objective import ChannelProblem
from eorinfer.errors import InputError


def _amplitude_target(problem: ChannelProblem, floor: float = 1e-3) -> FloatArray:
    g = problem.g2 / problem.g2z
    return np.where(g > floor, np.sqrt(problem.target / np.maximum(g, floor)), 0.0)


def idft_guess(problem: ChannelProblem) -> FloatArray:
    """Inverse DFT of the element-compensated amplitude target (the paper's initial guess).

    Parameters
    ----------
    problem : ChannelProblem

    Returns
    -------
    ndarray, shape (n_free,)
        Free parameters with the reference weight equal to 1.
    """
    a = problem.sqrt_omega**2 * np.cos(problem.zenith_angle_rad) * _amplitude_target(problem)
    counts = np.maximum(problem.cz, 1.0)
    w_free = (problem.cmat.T @ a) / counts
    w_ref = float(problem.c0 @ a)
    return w_free / w_ref


def amplitude_lstsq(problem: ChannelProblem) -> FloatArray:
    """Linear least squares on the amplitude target.

    Minimises sum_k Omega_k [sqrt(g2_k) G_a(n_k) - sqrt(P_hat_k g2z) G_a(z)]^2 (+ the
    imaginary part of G_a squared for non-symmetric layouts) over theta, with w_ref = 1.

    Parameters
    ----------
    problem : ChannelProblem

    Returns
    -------
    ndarray, shape (n_free,)
    """
    so = problem.sqrt_omega
    sg = np.sqrt(problem.g2)
    st = np.sqrt(problem.target * problem.g2z)
    a = so[:, None] * (sg[:, None] * problem.cmat - st[:, None] * problem.cz[None, :])
    b = -so * (sg * problem.c0 - st * problem.c0z)
    if problem.smat is not None:
        a = np.vstack([a, (so * sg)[:, None] * problem.smat])
        b = np.concatenate([b, -so * sg * problem.s0])
    theta, *_ = np.linalg.lstsq(a, b, rcond=None)
    return theta


@dataclass(frozen=True)
class EtaPenalty:
    """eta_max^2 (Eq. eta_max, DESIGN.md reading) as a differentiable function of theta.

    eta_max^2 = sum_k R(k)^2 / r(k) / R(0)^2 over directed baseline vectors k (k = 0 gives
    the 1/N term), with R(k) = sum_{(i,j) in B(k)} w_i w_j over all ordered pairs of the full
    layout and r(k) the number of such pairs among the kept antennas. Baseline vectors are
    grouped after rounding to 1 mm, so arbitrary layouts work too.
    """

    inverse: np.ndarray
    counts: FloatArray
    expansion: FloatArray
    fixed: FloatArray

    @classmethod
    def from_layout(cls, layout: Layout, kept: np.ndarray | None = None) -> EtaPenalty:
        """Precompute for ``layout`` and the kept antennas (default: all).

        Raises
        ------
        InputError
            If the kept antennas miss a baseline vector of the full layout.
        """
        dx = np.round(1000 * (layout.x_m[:, None] - layout.x_m[None, :])).astype(np.int64)
        dy = np.round(1000 * (layout.y_m[:, None] - layout.y_m[None, :])).astype(np.int64)
        _, inv, _ = np.unique(np.stack([dx.ravel(), dy.ravel()], 1), axis=0,
                              return_inverse=True, return_counts=True)
        inv = inv.ravel()
        k = np.ones(layout.n_antennas, bool) if kept is None else np.asarray(kept, bool)
        counts = np.bincount(inv, weights=np.outer(k, k).ravel().astype(float))
        if np.any(counts == 0):
            raise InputError("eta penalty: the kept antennas miss a baseline vector")
        return cls(inverse=inv, counts=counts, expansion=layout.expansion(),
                   fixed=layout.fixed())

    def value_and_grad(self, theta: FloatArray) -> tuple[float, FloatArray]:
        """eta_max^2 and its gradient with respect to theta (shape (n_free,))."""
        w = self.fixed + self.expansion @ theta
        ww = np.outer(w, w).ravel()
        r = np.bincount(self.inverse, weights=ww, minlength=len(self.counts))
        q = (r / self.counts)[self.inverse].reshape(len(w), len(w))
        e = float(np.sum(r * r / self.counts))
        s = float(w @ w)
        d = s * s
        grad_w = 2 * (q + q.T) @ w / d - e * 4 * s * w / d**2
        return e / d, grad_w @ self.expansion


@dataclass(frozen=True)
class SensitivityConstraint:
    """Sky efficiency epsilon(theta) of one channel and the constraint epsilon >= minimum.

    epsilon = w^T R w / (T_ant w^T w) with R the (real part of the) sky covariance of the
    antennas (:mod:`eorinfer.design.exact_noise`); the optimiser adds the one-sided residual
    sqrt(mu) max(0, ln minimum - ln epsilon), raising mu until the constraint holds.

    Attributes
    ----------
    r_norm : ndarray, shape (n_ant, n_ant)
        Re R_sky / T_ant (dimensionless, unit diagonal).
    expansion : ndarray, shape (n_ant, n_free)
    fixed : ndarray, shape (n_ant,)
    minimum : float
        Smallest allowed epsilon (> 0).
    """

    r_norm: FloatArray
    expansion: FloatArray
    fixed: FloatArray
    minimum: float

    @classmethod
    def from_covariance(cls, layout: Layout, r_sky: np.ndarray,
                        minimum: float) -> SensitivityConstraint:
        """Build from a full sky covariance matrix (n_ant, n_ant) of one channel, K."""
        r = np.real(np.asarray(r_sky))
        t_ant = float(np.mean(np.diag(r)))
        return cls(r_norm=r / t_ant, expansion=layout.expansion(), fixed=layout.fixed(),
                   minimum=float(minimum))

    def efficiency(self, theta: FloatArray) -> float:
        """epsilon at theta."""
        w = self.fixed + self.expansion @ np.asarray(theta, float)
        return float(w @ self.r_norm @ w / (w @ w))

    def log_grad(self, theta: FloatArray) -> tuple[float, FloatArray]:
        """ln epsilon and its gradient with respect to theta, shape (n_free,)."""
        w = self.fixed + self.expansion @ np.asarray(theta, float)
        rw = self.r_norm @ w
        a = max(float(w @ rw), 1e-300)
        b = float(w @ w)
        return float(np.log(a / b)), (2 * rw / a - 2 * w / b) @ self.expansion

    def satisfied(self, theta: FloatArray, rtol: float = EFFICIENCY_RTOL) -> bool:
        """Whether epsilon >= minimum (1 - rtol)."""
        return self.efficiency(theta) >= self.minimum * (1 - rtol)


@dataclass(frozen=True)
class ChannelSolution:
    """Result of one channel's optimisation.

    Attributes
    ----------
    theta : ndarray, shape (n_free,)
    objective : float
        Eq. fobj (sr), without penalties.
    nfev : int
        Residual evaluations.
    seconds : float
        Wall time, s.
    """

    theta: FloatArray
    objective: float
    nfev: int
    seconds: float


def _until_converged(step: Callable[[Any], Any], state: Any,
                     max_iterations: int) -> Iterator[Any]:
    """Apply ``step`` and yield each state until ``state.converged`` or ``max_iterations``."""
    for _ in range(max_iterations):
        state = step(state)
        yield state
        if state.converged:
            return


def _last(states: Iterator[Any], first: Any) -> Any:
    """Exhaust ``states`` and return the last one (``first`` if it yields nothing)."""
    last = first
    for last in states:  # noqa: B007 - only the final state is wanted
        pass
    return last


@dataclass(frozen=True)
class LMState:
    """State of the Levenberg-Marquardt kernel.

    Attributes
    ----------
    theta : ndarray, shape (n_free,)
    residuals : ndarray, shape (n_res,)
    cost : float
        Sum of squared residuals.
    damping : float
        Damping relative to the largest squared singular value of the scaled Jacobian.
    iteration : int
    nfev : int
        Residual evaluations so far.
    converged : bool
    """

    theta: FloatArray
    residuals: FloatArray
    cost: float
    damping: float
    iteration: int
    nfev: int
    converged: bool


class LevenbergMarquardt:
    """Levenberg-Marquardt with column scaling, solved through one SVD per iteration.

    Each step computes the SVD of the column-scaled Jacobian once; trying another damping
    costs a residual evaluation only. Kernel (:meth:`init`, :meth:`step`) and driver
    (:meth:`iterate`, :meth:`run`) are split as in STYLE.md item 4.

    Parameters
    ----------
    fun : callable
        theta (n_free,) -> residuals (n_res,).
    jac : callable
        theta -> Jacobian (n_res, n_free).
    rtol : float
        Converged when an accepted step lowers the cost by less than ``rtol`` relative.
    method : {"normal", "svd"}
        Solve the damped step through the eigen-decomposition of the scaled normal matrix
        (fast) or the SVD of the scaled Jacobian (more accurate for ill-conditioned problems).
    """

    def __init__(self, fun: object, jac: object, rtol: float = 1e-6,
                 method: str = "normal") -> None:
        self.fun = fun
        self.jac = jac
        self.rtol = rtol
        self.method = method

    def init(self, theta0: FloatArray) -> LMState:
        """State at ``theta0``."""
        theta = np.asarray(theta0, float).copy()
        r = self.fun(theta)
        return LMState(theta, r, float(r @ r), 1e-6, 0, 1, False)

    def step(self, state: LMState) -> LMState:
        """One iteration: increase the damping until the cost drops (or give up)."""
        jac = self.jac(state.theta)
        d = np.linalg.norm(jac, axis=0)
        d[d == 0] = 1.0
        js = jac / d
        if self.method == "svd":
            u, sv, vt = np.linalg.svd(js, full_matrices=False)
            ev, vecs, proj = sv * sv, vt.T, sv * (u.T @ state.residuals)
        else:  # normal equations, eigen-decomposed once so each damping costs O(n^2)
            ev, vecs = np.linalg.eigh(js.T @ js)
            ev = np.maximum(ev, 0.0)
            proj = vecs.T @ (js.T @ state.residuals)
        s2max = float(ev.max()) if ev.size else 1.0
        mu = state.damping
        nfev = state.nfev
        for _ in range(40):
            lam = mu * s2max
            delta = -(vecs @ (proj / (ev + lam))) / d
            trial = state.theta + delta
            r = self.fun(trial)
            nfev += 1
            cost = float(r @ r)
            if np.isfinite(cost) and cost < state.cost:
                small = (state.cost - cost) <= self.rtol * state.cost
                tiny = np.linalg.norm(delta) <= 1e-14 * (1 + np.linalg.norm(state.theta))
                return LMState(trial, r, cost, max(mu / 5, 1e-15), state.iteration + 1, nfev,
                               bool(small or tiny))
            mu *= 8
        return LMState(state.theta, state.residuals, state.cost, mu, state.iteration + 1, nfev,
                       True)

    def iterate(self, state: LMState, max_iterations: int) -> Iterator[LMState]:
        """Yield states until convergence or ``max_iterations`` steps."""
        return _until_converged(self.step, state, max_iterations)

    def run(self, theta0: FloatArray, max_iterations: int = 200) -> LMState:
        """Drive :meth:`iterate` and return the last state."""
        first = self.init(theta0)
        return _last(self.iterate(first, max_iterations), first)


def channel_residuals(problem: ChannelProblem, *, prev_beam: FloatArray | None = None,
                      smoothness: float = 0.0, eta: EtaPenalty | None = None,
                      eta_penalty: float = 0.0,
                      sensitivity: SensitivityConstraint | None = None,
                      sensitivity_weight: float = 0.0, prev_weights: FloatArray | None = None,
                      weight_smoothness: float = 0.0,
                      weight_maps: tuple[FloatArray, FloatArray] | None = None,
                      ) -> tuple[object, object]:
    """Residual and Jacobian functions of one channel, penalties included.

    The residual vector is [sqrt(Omega)(P~ - P_hat), sqrt(lambda Omega)(P~ - P~_prev),
    sqrt(mu) eta_max, sqrt(kappa) max(0, ln eps_min - ln eps), sqrt(nu) (w - w_prev) / |w_prev|];
    its squared norm is Eq. fobj + lambda * beam change + mu eta_max^2 + kappa * (sensitivity
    shortfall)^2 + nu * (relative weight change)^2 (``weight_maps`` = (w_fixed, M), w = w_fixed
    + M theta).

    Returns
    -------
    (callable, callable)
        ``fun(theta) -> (n_res,)`` and ``jac(theta) -> (n_res, n_free)``.
    """
    lam = float(smoothness) if prev_beam is not None else 0.0
    mu = float(eta_penalty) if eta is not None else 0.0
    kappa = float(sensitivity_weight) if sensitivity is not None else 0.0
    log_min = np.log(sensitivity.minimum) if kappa > 0 else 0.0
    nu = float(weight_smoothness) if prev_weights is not None and weight_maps else 0.0
    if nu > 0:
        w_scale = np.sqrt(nu) / np.linalg.norm(prev_weights)
        w_fixed, expansion = weight_maps

    def fun(theta: FloatArray) -> FloatArray:
        parts = [problem.residuals(theta)]
        if lam > 0:
            parts.append(np.sqrt(lam) * problem.sqrt_omega * (problem.beam(theta) - prev_beam))
        if mu > 0:
            parts.append(np.array([np.sqrt(mu * eta.value_and_grad(theta)[0])]))
        if kappa > 0:
            le, _ = sensitivity.log_grad(theta)
            parts.append(np.array([np.sqrt(kappa) * max(0.0, log_min - le)]))
        if nu > 0:
            parts.append(w_scale * (w_fixed + expansion @ theta - prev_weights))
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def jac(theta: FloatArray) -> FloatArray:
        j = problem.jacobian(theta)
        parts = [j]
        if lam > 0:
            parts.append(np.sqrt(lam) * j)
        if mu > 0:
            e2, g = eta.value_and_grad(theta)
            parts.append((np.sqrt(mu) * g / (2 * np.sqrt(e2)))[None, :])
        if kappa > 0:
            le, g = sensitivity.log_grad(theta)
            active = le < log_min
            parts.append((-np.sqrt(kappa) * g * active)[None, :])
        if nu > 0:
            parts.append(w_scale * expansion)
        return np.vstack(parts) if len(parts) > 1 else j

    return fun, jac


def solve_channel(problem: ChannelProblem, theta0: FloatArray | None = None, *,
                  max_iterations: int = 200, prev_beam: FloatArray | None = None,
                  smoothness: float = 0.0, eta: EtaPenalty | None = None,
                  eta_penalty: float = 0.0,
                  sensitivity: SensitivityConstraint | None = None,
                  prev_weights: FloatArray | None = None,
                  weight_smoothness: float = 0.0) -> ChannelSolution:
    """Levenberg-Marquardt on Eq. fobj (plus optional penalties) with the analytic Jacobian.

    Parameters
    ----------
    problem : ChannelProblem
    theta0 : ndarray, shape (n_free,), optional
        Start (default: :func:`amplitude_lstsq`).
    max_iterations : int
        Cap on LM iterations.
    prev_beam : ndarray, shape (n_pix,), optional
        Normalised beam of the neighbouring channel; with ``smoothness`` = lambda > 0 the
        objective gains lambda sum Omega (P~ - P~_prev)^2.
    smoothness : float
        lambda (dimensionless).
    eta : EtaPenalty, optional
    eta_penalty : float
        mu: the objective gains mu eta_max^2.
    sensitivity : SensitivityConstraint, optional
        epsilon >= minimum, enforced by a one-sided penalty whose weight kappa grows
        (``SENSITIVITY_WEIGHTS``) until the constraint holds to 0.1 %.
    prev_weights : ndarray, shape (n_ant,), optional
        Weights of the neighbouring channel; with ``weight_smoothness`` = nu > 0 (and a
        ``sensitivity`` that carries the weight maps) the objective gains
        nu |w - w_prev|^2 / |w_prev|^2.
    weight_smoothness : float

    Returns
    -------
    ChannelSolution
        ``objective`` is Eq. fobj alone (without penalties), comparable with PSO's.
    """
    t0 = time.perf_counter()
    x0 = amplitude_lstsq(problem) if theta0 is None else np.asarray(theta0, float)
    weights = (0.0,) if sensitivity is None else SENSITIVITY_WEIGHTS
    nfev = 0
    theta = x0
    for kappa in weights:
        fun, jac = channel_residuals(problem, prev_beam=prev_beam, smoothness=smoothness,
                                     eta=eta, eta_penalty=eta_penalty,
                                     sensitivity=sensitivity, sensitivity_weight=kappa,
                                     prev_weights=prev_weights,
                                     weight_smoothness=weight_smoothness,
                                     weight_maps=None if sensitivity is None else
                                     (sensitivity.fixed, sensitivity.expansion))
        state = LevenbergMarquardt(fun, jac).run(theta, max_iterations)
        theta, nfev = state.theta, nfev + state.nfev
        if sensitivity is None or sensitivity.satisfied(theta):
            break
    return ChannelSolution(theta=theta, objective=float(problem.objective(theta)),
                           nfev=nfev, seconds=time.perf_counter() - t0)


#: Successive weights kappa of the sensitivity penalty (relative to Eq. fobj in sr).
SENSITIVITY_WEIGHTS = (1e-4, 1e-2, 1.0, 1e2, 1e4)


def solve_sequence(problems: Sequence[ChannelProblem], *, max_iterations: int = 200,
                   smoothness: float = 0.0, eta: EtaPenalty | None = None,
                   eta_penalty: float = 0.0, start: Sequence[FloatArray | None] | None = None,
                   sensitivity: Sequence[SensitivityConstraint | None] | None = None,
                   weight_smoothness: float = 0.0) -> Iterator[ChannelSolution]:
    """Channels in order, each warm-started from the previous solution.

    Parameters
    ----------
    problems : sequence of ChannelProblem
        In frequency order.
    max_iterations, smoothness, eta, eta_penalty
        As :func:`solve_channel`; ``smoothness`` couples each channel to the previous one.
    start : sequence, optional
        Already-solved thetas (None where not yet solved), for resuming.
    sensitivity : sequence of SensitivityConstraint, optional
        One per channel (see :func:`solve_channel`).
    weight_smoothness : float
        Penalty on the relative weight change from the previous channel (needs
        ``sensitivity``, which carries the weight maps).

    Yields
    ------
    ChannelSolution
        One per channel, in order (a given ``start`` entry is re-evaluated, not re-solved).
    """
    prev: FloatArray | None = None
    prev_beam: FloatArray | None = None
    prev_w: FloatArray | None = None
    for i, prob in enumerate(problems):
        done = None if start is None else start[i]
        if done is not None:
            theta = np.asarray(done, float)
            sol = ChannelSolution(theta, float(prob.objective(theta)), 0, 0.0)
        else:
            sol = solve_channel(prob, prev, max_iterations=max_iterations, prev_beam=prev_beam,
                                smoothness=smoothness, eta=eta, eta_penalty=eta_penalty,
                                sensitivity=None if sensitivity is None else sensitivity[i],
                                prev_weights=prev_w, weight_smoothness=weight_smoothness)
        prev, prev_beam = sol.theta, prob.beam(sol.theta)
        sc = None if sensitivity is None else sensitivity[i]
        prev_w = None if sc is None else sc.fixed + sc.expansion @ sol.theta
        yield sol


# --------------------------------------------------------------------------------------------
# Joint fit: theta(nu) = B b(nu), Legendre basis b in scaled frequency
# --------------------------------------------------------------------------------------------
