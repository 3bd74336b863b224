"""Maximally smooth foregrounds: derivative-constrained polynomials (Bevins et al. 2021).

A maximally smooth function (MSF; Bevins et al. 2021, MNRAS 502, 4405) of order N is a
polynomial whose derivatives of order m = 2 .. N do not cross zero in the band: each keeps one
sign s_m in {+1, -1}. Here the polynomial multiplies a power law of fixed index beta,

    T_fg(nu) = (nu/nu_0)^beta p(x),   p(x) = sum_{i=0}^{N} a_i x^i  [K],   x = ln(nu/nu_0),
    s_m d^m p / dx^m >= 0 at every channel, m = 2 .. N,

the ``linlog`` basis with the MSF constraints on its polynomial. T_fg is linear in a. The power
law takes out the sky's steep fall (a pure power law of index beta is p = a_0, whose
derivatives are all zero), so the constraints act on the departures from it: a 21 cm trough
bends p both ways and is not maximally smooth, where the derivatives of T itself (of order
beta^m T ~ 10^4 K) would hide it.

For fixed signs the best fit is a convex quadratic program (least squares under linear
inequality constraints). It is solved here without the maxsmooth package, by the least-distance
reduction of Lawson and Hanson (1974, ch. 23): with the whitened design A = Q R, the problem
min |z|^2 subject to E z >= f is the non-negative least-squares problem of
:func:`scipy.optimize.nnls` on [E^T; f^T], solved on a working set of constraint rows that
grows by the most violated row of each order until none is violated. The MSF fit is the best
over all 2^(N-1) sign patterns (maxsmooth navigates them heuristically); here it is found
exactly by branch and bound, the patterns ordered by a lower bound of their chi^2 (an
unconstrained polynomial that already keeps its signs is the answer at once).

Likelihood
----------
:class:`MaxSmoothProfileLikelihood` is a **profile** likelihood, not a marginal one: for each
21 cm parameter vector phi the coefficients (and signs) are set to the constrained best fit of
T_obs - T_21(phi), ln L(phi) = -chi^2_MSF(phi) / 2 - sum ln sigma - n/2 ln 2 pi. The
foreground priors play no part (no Occam factor of the coefficients enters ln Z, so ln Z of a
maxsmooth fit is not comparable with a marginalised family's).

Diagnostic
----------
:func:`smoothness_test` asks whether a residual (data minus the posterior-median signal) is
itself maximally smooth: the best constrained fit against the unconstrained polynomial of the
same order. It passes when

    chi^2_MSF / chi^2_poly - 1 <= 3 sqrt(2 / dof)      (dof = n_freq - N - 1),

i.e. the constraints cost less than three standard deviations of a reduced chi^2.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from scipy.optimize import nnls

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground.base import Foreground, check_freqs, weighted_lstsq

SIGMA_THRESHOLD = 3.0
"""The diagnostic fails when chi^2_MSF / chi^2_poly - 1 exceeds this many sqrt(2 / dof)."""

LN2PI = math.log(2.0 * math.pi)


class MaxSmoothForeground(Foreground):
    """T = (nu/nu_0)^beta sum_i a_i (ln(nu/nu_0))^i in K, polynomial maximally smooth.

    Parameters
    ----------
    degree : int
        Polynomial order N >= 2 (N + 1 coefficients; N - 1 constrained derivatives).
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Fixed spectral index of the power law the polynomial multiplies.
    """

    name = "maxsmooth"
    is_linear = True
    profile = True
    """Fitted through :class:`MaxSmoothProfileLikelihood` (the coefficients are profiled)."""

    def __init__(self, degree: int, ref_freq_mhz: float, beta: float = -2.5) -> None:
        super().__init__(degree, ref_freq_mhz)
        if not np.isfinite(beta):
            raise ConfigError("foreground.beta", beta, "a finite spectral index")
        self.beta = float(beta)

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """(nu/nu_0)^beta x^i, i = 0..degree, shape (n_freq, degree + 1)."""
        ratio = check_freqs(freq_mhz) / self.ref_freq_mhz
        return ratio[:, None] ** self.beta * self.powers(freq_mhz)

    def derivative_basis(self, freq_mhz: FloatArray, order: int) -> FloatArray:
        """d^order p / dx^order as rows acting on a: shape (n_freq, degree + 1).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        order : int
            Derivative order m >= 0 (of the polynomial p(x), x = ln(nu/nu_0)).
        """
        x = self.log_ratio(freq_mhz)
        out = np.zeros((x.size, self.n_coef))
        for i in range(order, self.n_coef):
            out[:, i] = math.perm(i, order) * x ** (i - order)
        return out

    def __call__(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """T in K, shape (n_freq,) or (n_batch, n_freq)."""
        return self.linear_part(freq_mhz, coeffs)

    def fit(self, freq_mhz: FloatArray, t_k: FloatArray,
            sigma_k: FloatArray | None = None) -> FloatArray:
        """The maximally smooth weighted least-squares fit (best sign pattern).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        t_k : ndarray, shape (n_freq,)
            Temperatures in K.
        sigma_k : ndarray, shape (n_freq,), optional
            Noise sd in K (None: unweighted).

        Returns
        -------
        ndarray, shape (degree + 1,)
        """
        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        sig = np.ones_like(t) if sigma_k is None else sigma_k
        return MsfSolver(self, freq, sig).best(t)[1]

    def describe(self) -> dict[str, object]:
        """Short description including the fixed spectral index."""
        out = super().describe()
        out["beta"] = self.beta
        return out


def sign_string(signs: tuple[int, ...] | FloatArray) -> str:
    """'+-+-' for the signs s_m of d^m p/dx^m, m = 2, 3, ..."""
    return "".join("+" if s > 0 else "-" for s in signs)


class MsfSolver:
    """Constrained least squares of one MSF family on one grid with one noise (cached).

    The whitened design, its QR factors and the constraint rows are computed once; a fit is
    then one product (constraints inactive) or one small NNLS per sign pattern.

    Parameters
    ----------
    family : MaxSmoothForeground
        The family (order N, nu_0, beta).
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K.
    """

    def __init__(self, family: MaxSmoothForeground, freq_mhz: FloatArray,
                 sigma_k: FloatArray) -> None:
        freq = check_freqs(freq_mhz)
        sig = np.broadcast_to(np.asarray(sigma_k, float), freq.shape)
        if not np.all(np.isfinite(sig)) or np.any(sig <= 0):
            raise InputError("sigma must be finite and > 0 K in every channel")
        if family.degree < 2 or family.n_coef >= freq.size:
            raise ConfigError("foreground.degree", family.degree,
                              f"2 .. {freq.size - 2} for 'maxsmooth' on {freq.size} channels")
        self.family = family
        self.freq_mhz = freq
        self.w = 1.0 / sig
        self.basis = family.basis(freq)
        self._aw = self.basis * self.w[:, None]
        self.scale = np.linalg.norm(self._aw, axis=0)
        self.q, self.r = np.linalg.qr(self._aw / self.scale)
        self.r_inv = np.linalg.solve(self.r, np.eye(family.n_coef))
        # rows: d^m p/dx^m at each channel, m = 2..N, in the scaled coefficients, unit norm
        g = np.vstack([family.derivative_basis(freq, m) for m in range(2, family.degree + 1)])
        g = g / self.scale
        e = g @ self.r_inv
        # unit rows in z (whitened) space: e @ z is the distance of z to each constraint plane
        self._e_unit = e / np.linalg.norm(e, axis=1)[:, None]
        self._n_freq = freq.size
        self.patterns = tuple(itertools.product((1, -1), repeat=family.degree - 1))
        self._pattern_index = (np.asarray(self.patterns) < 0).astype(int)

    def _rows(self, signs: tuple[int, ...]) -> FloatArray:
        if len(signs) != self.family.degree - 1:
            raise InputError(f"maxsmooth of order {self.family.degree} needs "
                             f"{self.family.degree - 1} derivative signs; got {len(signs)}")
        return np.repeat(np.asarray(signs, float), self._n_freq)

    def _solve(self, b: FloatArray, c0: FloatArray, signs: tuple[int, ...], shortcut: bool,
               stop_above: float = math.inf) -> tuple[FloatArray | None, float]:
        """The fit under one pattern; ``(None, inf)`` once its |z|^2 exceeds ``stop_above``."""
        e = self._e_unit * self._rows(signs)[:, None]
        f = -(e @ c0)
        if shortcut and np.all(f <= 0.0):
            z = np.zeros_like(c0)
        else:
            z = _cutting_plane(e, f, self.family.degree - 1, stop_above)
            if z is None:
                return None, math.inf
        coeffs = (self.r_inv @ (z + c0)) / self.scale
        resid = b - self._aw @ coeffs
        return coeffs, float(resid @ resid)

    def fit(self, t_k: FloatArray, signs: tuple[int, ...],
            shortcut: bool = True) -> tuple[FloatArray, float]:
        """Best coefficients under one sign pattern and their chi^2.

        Parameters
        ----------
        t_k : ndarray, shape (n_freq,)
            The spectrum to fit, K.
        signs : tuple of int
            s_m for m = 2..N.
        shortcut : bool
            Return the unconstrained fit when it already keeps the signs (False: always
            solve the QP; the answer is the same).

        Returns
        -------
        coeffs : ndarray, shape (N + 1,)
        chi2 : float
        """
        b = np.asarray(t_k, float) * self.w
        coeffs, chi2 = self._solve(b, self.q.T @ b, tuple(signs), shortcut)
        assert coeffs is not None
        return coeffs, chi2

    def best(self, t_k: FloatArray) -> tuple[tuple[int, ...], FloatArray, float]:
        """The MSF fit: the sign pattern, coefficients and chi^2 of the smallest chi^2.

        Exact over all 2^(N-1) patterns, by branch and bound: a pattern's chi^2 is at least
        the unconstrained chi^2 plus the squared distance (in whitened units) of the
        unconstrained fit to its most violated constraint plane, so the patterns are solved
        in the order of that bound and the search stops when the bound exceeds the best
        chi^2 found. An unconstrained polynomial that keeps its signs is the answer at once.

        Returns
        -------
        signs : tuple of int
        coeffs : ndarray, shape (N + 1,)
        chi2 : float
        """
        b = np.asarray(t_k, float) * self.w
        c0 = self.q.T @ b
        d = (self._e_unit @ c0).reshape(self.family.degree - 1, self._n_freq)
        # violation of s_m = +1 (some row < 0) and of s_m = -1 (some row > 0), per order m
        viol = np.column_stack([np.maximum(0.0, -d.min(axis=1)), np.maximum(0.0, d.max(axis=1))])
        pat = self._pattern_index  # (n_patterns, N - 1): column 0 for +1, 1 for -1
        bound = np.max(viol[np.arange(d.shape[0]), pat] ** 2, axis=1)
        r0 = b - self.q @ c0
        chi2_free = float(r0 @ r0)  # not b @ b - c0 @ c0: that cancels to ~1e-3 at 1e12
        best: tuple[tuple[int, ...], FloatArray, float] | None = None
        for k in np.argsort(bound, kind="stable"):
            if best is not None and chi2_free + bound[k] >= best[2]:
                break
            signs = self.patterns[k]
            limit = math.inf if best is None else best[2] - chi2_free
            coeffs, chi2 = self._solve(b, c0, signs, True, limit)
            if coeffs is not None and (best is None or chi2 < best[2]):
                best = (signs, coeffs, chi2)
        assert best is not None
        return best

    def unconstrained(self, t_k: FloatArray) -> tuple[FloatArray, float]:
        """The ordinary weighted least-squares polynomial of the same order and its chi^2."""
        coeffs = weighted_lstsq(self.basis, np.asarray(t_k, float), 1.0 / self.w)
        resid = (np.asarray(t_k, float) - self.basis @ coeffs) * self.w
        return coeffs, float(resid @ resid)


def _cutting_plane(e: FloatArray, f: FloatArray, n_blocks: int,
                   stop_above: float = math.inf, tol: float = 1e-10,
                   max_rounds: int = 8) -> FloatArray | None:
    """:func:`_least_distance` on all rows, by adding violated rows to a small working set.

    Starts from the most violated row of each derivative order (``n_blocks`` equal blocks of
    rows), solves the least-distance problem on the working set, adds each order's most
    violated row, and repeats until no row is violated by more than ``tol`` (whitened units):
    the solution of a relaxation that satisfies every constraint is the full problem's.
    Each relaxation's |z|^2 is a lower bound of the full one: ``None`` once it exceeds
    ``stop_above``. After ``max_rounds`` the full problem is solved at once.
    """
    n_rows = f.size // n_blocks
    work = np.zeros(f.size, bool)
    viol = f.copy()
    z = np.zeros(e.shape[1])
    for _ in range(max_rounds):
        blocks = viol.reshape(n_blocks, n_rows)
        worst = np.argmax(blocks, axis=1)
        add = worst[blocks[np.arange(n_blocks), worst] > tol] + np.flatnonzero(
            blocks[np.arange(n_blocks), worst] > tol) * n_rows
        if add.size == 0:
            return z
        work[add] = True
        z = _least_distance(e[work], f[work])
        if float(z @ z) > stop_above:
            return None
        viol = f - e @ z
    return _least_distance(e, f)  # many rounds: every row at once is cheaper


def _least_distance(e: FloatArray, f: FloatArray) -> FloatArray:
    """argmin |z|^2 subject to e @ z >= f (Lawson-Hanson LDP through NNLS).

    ``z = 0`` must not be the only feasible point; here a = 0 is feasible, so a solution
    always exists.
    """
    n = e.shape[1]
    m = np.vstack([e.T, f[None, :]])
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    u, _ = nnls(m, rhs, maxiter=50 * m.shape[1])
    r = m @ u - rhs
    if abs(r[-1]) < 1e-300:  # pragma: no cover - infeasible, impossible here
        raise InputError("maxsmooth: the sign constraints admit no solution")
    return -r[:n] / r[-1]


class MaxSmoothProfileLikelihood:
    """Profile likelihood of the 21 cm parameters with a maximally smooth foreground.

    ln L(phi) = -chi^2_MSF(T_obs - T_21(phi)) / 2 - sum ln sigma - n/2 ln 2 pi, the
    coefficients and derivative signs at their constrained best fit for each phi (a profile,
    not a marginal).

    Parameters
    ----------
    t_obs_k : ndarray, shape (n_freq,)
        Measured temperatures in K.
    sky_model : SkyModel
        Its ``foreground.model`` a :class:`MaxSmoothForeground`; its ``signal_names`` become
        ``param_names`` and ``signal_k(phi (B, P)) -> (B, n_freq)`` gives T_21 in K.
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K.
    """

    profile = True

    def __init__(self, t_obs_k: FloatArray, sky_model: Any, sigma_k: FloatArray) -> None:
        family = sky_model.foreground.model
        if not isinstance(family, MaxSmoothForeground):
            raise ConfigError("foreground.model", getattr(family, "name", "?"), "'maxsmooth'")
        self.sky_model = sky_model
        self.freq_mhz = np.asarray(sky_model.freq_mhz, float)
        self.t_obs_k = np.asarray(t_obs_k, float)
        self.sigma_k = np.broadcast_to(np.asarray(sigma_k, float), self.t_obs_k.shape).copy()
        self.solver = MsfSolver(family, self.freq_mhz, self.sigma_k)
        self.param_names = tuple(sky_model.signal_names)
        self._const = -0.5 * self.t_obs_k.size * LN2PI - float(np.sum(np.log(self.sigma_k)))

    def _residual(self, phi: FloatArray) -> FloatArray:
        rows = np.atleast_2d(np.asarray(phi, float))
        if not self.param_names:
            return np.broadcast_to(self.t_obs_k, (rows.shape[0], self.t_obs_k.size))
        return self.t_obs_k - self.sky_model.signal_k(rows)

    def log_likelihood(self, phi: FloatArray) -> FloatArray | float:
        """ln L_profile, phi (n_signal,) -> float or (B, n_signal) -> (B,)."""
        ph = np.asarray(phi, float)
        out = np.array([self._const - 0.5 * self.solver.best(row)[2]
                        for row in self._residual(ph)])
        out = np.where(np.isfinite(out), out, -np.inf)
        return float(out[0]) if ph.ndim == 1 else out

    __call__ = log_likelihood

    def conditional_foreground(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """MSF best-fit coefficients at phi and the unconstrained covariance.

        The covariance (B^T N^-1 B)^-1 ignores the constraints (an approximation where one
        is active).

        Returns
        -------
        mean : ndarray, shape (N + 1,)
        cov : ndarray, shape (N + 1, N + 1)
        """
        coeffs = self.solver.best(self._residual(phi)[0])[1]
        sc = self.solver.r_inv / self.solver.scale[:, None]
        return coeffs, sc @ sc.T


def smoothness_test(freq_mhz: FloatArray, residual_k: FloatArray, sigma_k: FloatArray,
                    family: MaxSmoothForeground,
                    threshold_sigma: float = SIGMA_THRESHOLD) -> dict[str, Any]:
    """Is a spectrum maximally smooth? The MSF fit against the unconstrained polynomial.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    residual_k : ndarray, shape (n_freq,)
        The spectrum to test in K (data minus the fitted 21 cm signal).
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K.
    family : MaxSmoothForeground
        Order N, nu_0 and beta.
    threshold_sigma : float
        Pass when chi^2_MSF / chi^2_poly - 1 <= threshold_sigma sqrt(2 / dof).

    Returns
    -------
    dict
        ``passes`` (bool), ``chi2_msf``, ``chi2_poly``, ``dof``, ``ratio``
        (chi^2_MSF / chi^2_poly), ``threshold`` (the largest ratio - 1 that passes),
        ``threshold_sigma``, ``signs`` (the best fit's s_m, '+-..' for m = 2..N) and
        ``line`` (one sentence for the console and the verdicts).
    """
    solver = MsfSolver(family, freq_mhz, sigma_k)
    signs, _, chi2_msf = solver.best(residual_k)
    _, chi2_poly = solver.unconstrained(residual_k)
    dof = int(np.size(freq_mhz) - family.n_coef)
    ratio = chi2_msf / chi2_poly if chi2_poly > 0 else (1.0 if chi2_msf == 0 else math.inf)
    limit = float(threshold_sigma * math.sqrt(2.0 / dof))
    passes = bool(ratio - 1.0 <= limit)
    line = (f"maxsmooth: data - median signal is {'' if passes else 'NOT '}maximally smooth "
            f"(chi2/dof {chi2_msf / dof:.4g} constrained vs {chi2_poly / dof:.4g} "
            f"unconstrained, ratio - 1 = {ratio - 1.0:.3g} {'<=' if passes else '>'} "
            f"{limit:.3g} = {threshold_sigma:g} sqrt(2/dof); derivative signs "
            f"m=2..{family.degree}: {sign_string(signs)})")
    return {"passes": passes, "chi2_msf": chi2_msf, "chi2_poly": chi2_poly, "dof": dof,
            "ratio": ratio, "threshold": limit, "threshold_sigma": float(threshold_sigma),
            "signs": sign_string(signs), "line": line}


def weighted_median(samples: FloatArray, weights: FloatArray) -> FloatArray:
    """Per-column weighted median of samples (n, P) with weights (n,), shape (P,)."""
    x = np.asarray(samples, float)
    w = np.asarray(weights, float)
    out = np.empty(x.shape[1])
    for j in range(x.shape[1]):
        order = np.argsort(x[:, j])
        cw = np.cumsum(w[order])
        out[j] = x[order, j][np.searchsorted(cw, 0.5 * cw[-1])]
    return out


def residual_smoothness(result: Any, likelihood: MaxSmoothProfileLikelihood,
                        priors: Any = None,
                        threshold_sigma: float = SIGMA_THRESHOLD) -> dict[str, Any]:
    """:func:`smoothness_test` of the data minus a run's posterior-median 21 cm signal.

    Parameters
    ----------
    result : Result
        A sampler run on ``likelihood`` (``samples``, ``weights``, ``param_names``: the free
        parameters).
    likelihood : MaxSmoothProfileLikelihood
    priors : PriorSet, optional
        Inserts the fixed parameters (``full``) when the run explored fewer than
        ``likelihood.param_names``.
    threshold_sigma : float
        See :func:`smoothness_test`.

    Returns
    -------
    dict
        :func:`smoothness_test`'s, plus ``median`` (name -> posterior median, fixed values
        included).
    """
    names = tuple(likelihood.param_names)
    med = weighted_median(np.asarray(result.samples, float), np.asarray(result.weights, float))
    if priors is not None and len(med) != len(names):
        med = np.asarray(priors.full(med), float)
    if len(med) != len(names):
        raise InputError(f"the run has {len(med)} parameters; the likelihood takes "
                         f"{len(names)} ({', '.join(names)}): pass its priors")
    signal = likelihood.t_obs_k - likelihood._residual(med)[0]
    out = smoothness_test(likelihood.freq_mhz, likelihood.t_obs_k - signal, likelihood.sigma_k,
                          likelihood.sky_model.foreground.model, threshold_sigma)
    out["median"] = dict(zip(names, med.tolist(), strict=True))
    return out


def write_smoothness_verdict(results: dict[str, Any], likelihood: MaxSmoothProfileLikelihood,
                             out: Any, priors: Any = None) -> dict[str, Any]:
    """Add each run's :func:`residual_smoothness` to ``out/verdicts.json`` (key and lines).

    Parameters
    ----------
    results : dict of str -> Result
        The fit's runs.
    likelihood : MaxSmoothProfileLikelihood
    out : path
        The fit folder holding ``verdicts.json`` (written by the fit just before).
    priors : PriorSet, optional
        The problem's (inserts fixed parameters, see :func:`residual_smoothness`).

    Returns
    -------
    dict
        sampler name -> diagnostic (also under ``"maxsmooth"`` in ``verdicts.json``; its
        ``line`` is appended to ``"lines"``, which ``eorinfer fit`` prints).
    """
    import json
    from pathlib import Path

    from eorinfer.utils.io import atomic_write_text

    path = Path(out) / "verdicts.json"
    body = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {"lines": []}
    diag = {name: residual_smoothness(res, likelihood, priors) for name, res in results.items()}
    body["maxsmooth"] = diag
    body.setdefault("lines", []).extend(f"{name}: {d['line']}" for name, d in diag.items())
    text = json.dumps(body, indent=1, default=float).replace("NaN", "null")
    atomic_write_text(path, text.replace("Infinity", "null") + "\n")
    return diag
