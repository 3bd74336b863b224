"""The joint design fit: all channels at once, the weights polynomials in frequency.

:func:`solve_joint` fits every channel together with the free weights as Legendre polynomials
of frequency (degree ``J - 1``), so the beam cannot jump between channels (see DESIGN.md, "A
lesson from probing the design"). It is a small LM kernel (``init``/``step``) with a driver
(``iterate``/``run``) in the style of STYLE.md item 4, on the per-channel residuals of
:func:`eorinfer.design.optimise.channel_residuals`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre

from eorinfer._typing import FloatArray
from eorinfer.design.objective import ChannelProblem
from eorinfer.design.optimise import (
    SensitivityConstraint,
    _last,
    _until_converged,
    channel_residuals,
)


def legendre_basis(freq_mhz: FloatArray, n_terms: int) -> FloatArray:
    """Legendre polynomials P_0..P_{J-1} of the frequency scaled to [-1, 1], shape (F, J)."""
    f = np.asarray(freq_mhz, float)
    span = f.max() - f.min()
    x = np.zeros_like(f) if span == 0 else 2 * (f - f.min()) / span - 1
    return legendre.legvander(x, n_terms - 1)


@dataclass(frozen=True)
class JointState:
    """State of the joint LM kernel.

    Attributes
    ----------
    coeffs : ndarray, shape (n_free, J)
        theta(nu) = coeffs @ b(nu).
    cost : float
        Sum over channels of Eq. fobj, sr.
    damping : float
        LM damping mu (relative to diag(H)).
    iteration : int
    converged : bool
    """

    coeffs: FloatArray
    cost: float
    damping: float
    iteration: int
    converged: bool


class JointLM:
    """Levenberg-Marquardt over all channels with polynomial-in-frequency weights.

    The Gauss-Newton matrix is assembled channel by channel as
    H = sum_nu (J_nu^T J_nu) kron (b_nu b_nu^T) and g = sum_nu (J_nu^T r_nu) kron b_nu, so
    memory stays O((n_free J)^2).

    Parameters
    ----------
    problems : sequence of ChannelProblem
        One per channel, same layout.
    basis : ndarray, shape (n_chan, J)
        Frequency basis values.
    rtol : float
        Stop when a step lowers the cost by less than ``rtol`` relative.
    """

    def __init__(self, problems: Sequence[ChannelProblem], basis: FloatArray,
                 rtol: float = 1e-9,
                 sensitivity: Sequence[SensitivityConstraint | None] | None = None,
                 sensitivity_weight: float = 1.0) -> None:
        self.problems = list(problems)
        self.basis = np.asarray(basis, float)
        self.rtol = rtol
        cons = [None] * len(self.problems) if sensitivity is None else list(sensitivity)
        # per channel: Eq. fobj residuals plus the one-sided sensitivity residual
        self.fns = [channel_residuals(p, sensitivity=c, sensitivity_weight=sensitivity_weight)
                    if c is not None else (p.residuals, p.jacobian)
                    for p, c in zip(self.problems, cons)]

    def thetas(self, coeffs: FloatArray) -> FloatArray:
        """Per-channel parameters, shape (n_chan, n_free)."""
        return self.basis @ coeffs.T

    def cost(self, coeffs: FloatArray) -> float:
        """Total objective (sr), sensitivity penalties included."""
        th = self.thetas(coeffs)
        return float(sum(float(r @ r) for r in (f(t) for (f, _), t in zip(self.fns, th))))

    def init(self, thetas: FloatArray) -> JointState:
        """Start from per-channel solutions projected onto the basis (least squares)."""
        coeffs, *_ = np.linalg.lstsq(self.basis, np.asarray(thetas, float), rcond=None)
        coeffs = coeffs.T
        return JointState(coeffs, self.cost(coeffs), 1e-3, 0, False)

    def _normal_equations(self, coeffs: FloatArray) -> tuple[FloatArray, FloatArray]:
        nf, nj = coeffs.shape
        h = np.zeros((nf * nj, nf * nj))
        g = np.zeros(nf * nj)
        for (fun, jfun), th, b in zip(self.fns, self.thetas(coeffs), self.basis):
            jac = jfun(th)
            r = fun(th)
            h += np.kron(jac.T @ jac, np.outer(b, b))
            g += np.kron(jac.T @ r, b)
        return h, g

    def step(self, state: JointState) -> JointState:
        """One accepted LM step (the damping grows until the cost decreases)."""
        h, g = self._normal_equations(state.coeffs)
        diag = np.diag(h).copy()
        diag[diag <= 0] = 1.0
        mu = state.damping
        for _ in range(30):
            try:
                delta = np.linalg.solve(h + mu * np.diag(diag), -g)
            except np.linalg.LinAlgError:
                mu *= 10
                continue
            trial = state.coeffs + delta.reshape(state.coeffs.shape)
            cost = self.cost(trial)
            if np.isfinite(cost) and cost < state.cost:
                converged = (state.cost - cost) < self.rtol * state.cost
                return JointState(trial, cost, max(mu / 3, 1e-12), state.iteration + 1,
                                  converged)
            mu *= 4
        return JointState(state.coeffs, state.cost, mu, state.iteration + 1, True)

    def iterate(self, state: JointState, max_iterations: int) -> Iterator[JointState]:
        """Yield states until convergence or ``max_iterations`` steps."""
        return _until_converged(self.step, state, max_iterations)

    def run(self, thetas: FloatArray, max_iterations: int = 100) -> JointState:
        """Drive :meth:`iterate` to the end and return the last state."""
        first = self.init(thetas)
        return _last(self.iterate(first, max_iterations), first)


def solve_joint(problems: Sequence[ChannelProblem], freq_mhz: FloatArray, start: FloatArray, *,
                degree: int = 8, max_iterations: int = 100,
                sensitivity: Sequence[SensitivityConstraint | None] | None = None,
                ) -> tuple[FloatArray, JointState]:
    """Weights as degree-``degree`` polynomials in frequency, fitted to all channels at once.

    Parameters
    ----------
    problems : sequence of ChannelProblem
        One per channel of ``freq_mhz``.
    freq_mhz : ndarray, shape (n_chan,)
    start : ndarray, shape (n_chan, n_free)
        Per-channel solutions (e.g. from :func:`solve_sequence`) to start from.
    degree : int
        Polynomial degree; capped at n_chan - 1.
    max_iterations : int
    sensitivity : sequence of SensitivityConstraint, optional
        One per channel: the one-sided penalty of :func:`channel_residuals` with kappa = 1
        (large against Eq. fobj) joins the joint fit.

    Returns
    -------
    thetas : ndarray, shape (n_chan, n_free)
    state : JointState
        ``cost`` includes the sensitivity penalties.
    """
    nj = min(degree + 1, len(freq_mhz))
    lm = JointLM(problems, legendre_basis(freq_mhz, nj), sensitivity=sensitivity)
    state = lm.run(start, max_iterations)
    return lm.thetas(state.coeffs), state
