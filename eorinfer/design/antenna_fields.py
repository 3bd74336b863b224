"""The weight design and the pruning with a complex field per antenna (issue #26 item 2).

An element with ``per_antenna_fields`` (the embedded LPDA, :mod:`eorinfer.beam.embedded`)
gives antenna i its own complex field F_i = (F_theta, F_phi) (sqrt(gain), referred to its
own position; :mod:`eorinfer.beam.embedded_fields`). The station beam is then

    P(n) = sum_c abs(sum_i w_i a_i(n) F_c,i(n))^2,   a_i = exp(i k (x_i n_x + y_i n_y)),

over the two components c, and with real weights w = w_fixed + M theta each component is
linear in theta: E_c = B_c theta + b_c with B_c = (a F_c) M. :class:`FieldChannelProblem` is
Eq. fobj on that beam, normalised to its zenith value P(z) = sum_c abs(sum_i w_i F_c,i(z))^2
(no longer abs(g(z))^2 (sum_i w_i)^2), with its analytic Jacobian; the optimisers use it
through the same ``beam`` / ``residuals`` / ``jacobian`` as :class:`ChannelProblem`. Its
``cmat`` ... ``g2z`` are those of the reference antenna's pattern for every antenna, so the
initial guesses (IDFT, amplitude least squares) are the identical-element ones.

Mirror symmetry
---------------
The ``grid`` layout ties w(p, q) = w(-p, q) = w(p, -q). With a field per antenna the beam of
such weights is mirror symmetric when the fields are: F_(-p,q)(n) = (-F_theta,(p,q)(M_x n),
F_phi,(p,q)(M_x n)) and likewise in y (the convention of
:func:`eorinfer.beam.embedded_fields.mirror_field`), which the embedded position classes give
by construction. :func:`mirror_asymmetry` measures it on the objective pixels (the beam of
seeded random symmetric weights against the beam in the mirrored directions); the setup folds
the pixels to one quadrant only when it is below 1e-6, and records the number
(``settings["element_patterns"]``), so a design says when its patterns break the symmetry.

Pruning
-------
The correlation paradigm (:mod:`eorinfer.design.correlation`) measures each baseline vector
k on the kept pairs only and weighs their mean correlation with A(k) = sum_{B(k)} w_i w_j:
its beam is P_corr(n) = sum_ij Q_ij a_i conj(a_j) F_i . conj(F_j), Q_ij = A(k_ij) / r(k_ij)
on kept pairs (r the number of kept pairs of k), which is the full array's P when equal
baselines have equal pattern products. :func:`pruning_pattern_error` states the error when
they do not: the rms relative difference
eps = sqrt(sum_k Omega_k (P_corr - P)^2 / sum_k Omega_k P^2) over the upper hemisphere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.design.layouts import Layout
from eorinfer.design.objective import ChannelProblem, PixelSet, build_problem, phases
from eorinfer.errors import InputError

MIRROR_RTOL = 1e-6
"""Largest relative asymmetry of the beam (symmetric weights) for the quadrant fold."""

PRUNE_ERROR_DEFINITION = (
    "rms over the upper hemisphere of (P_corr - P_full) / rms of P_full, per channel: P_full "
    "the full array's beam with each antenna's own field, P_corr the correlation paradigm's "
    "(each baseline vector's kept pairs, weighted A(k)/r(k))")


def has_antenna_fields(element: Any) -> bool:
    """True when ``element`` gives each antenna its own complex field."""
    return bool(getattr(element, "per_antenna_fields", False))


@dataclass(frozen=True, eq=False)
class ChannelFields:
    """The antennas' complex fields of one channel on a set of directions.

    Attributes
    ----------
    freq_mhz : float
    group_of : ndarray of int, shape (n_ant,)
        Which of the distinct fields each antenna has.
    fields : ndarray of complex, shape (n_group, 2, n_dir)
        (F_theta, F_phi) of each distinct field on the directions, sqrt(gain).
    zenith : ndarray of complex, shape (n_group, 2)
        The same at the zenith.
    """

    freq_mhz: float
    group_of: np.ndarray
    fields: np.ndarray
    zenith: np.ndarray

    def antenna_fields(self) -> np.ndarray:
        """F of every antenna, shape (2, n_dir, n_ant)."""
        return np.transpose(self.fields[self.group_of], (1, 2, 0))

    def power_of(self, antenna: int) -> tuple[FloatArray, float]:
        """abs(F)^2 of one antenna on the directions (n_dir,) and at the zenith."""
        g = self.group_of[antenna]
        return ((np.abs(self.fields[g]) ** 2).sum(axis=0),
                float((np.abs(self.zenith[g]) ** 2).sum()))


def channel_fields(element: Any, x_m: FloatArray, y_m: FloatArray, freq_mhz: FloatArray,
                   n: FloatArray) -> list[ChannelFields]:
    """The antennas' fields of every channel on the directions ``n``.

    Parameters
    ----------
    element : Beam with ``per_antenna_fields``
        ``antenna_groups(x_m, y_m)`` and ``position_field(p, q, freq_mhz, n)``.
    x_m, y_m : ndarray, shape (n_ant,)
        Antenna positions east and north of the centre, m.
    freq_mhz : ndarray, shape (n_freq,)
    n : ndarray, shape (n_dir, 3)

    Returns
    -------
    list of ChannelFields
        One per channel.
    """
    freq = np.atleast_1d(np.asarray(freq_mhz, float))
    groups = element.antenna_groups(x_m, y_m)
    group_of = np.empty(len(np.asarray(x_m).ravel()), dtype=np.int64)
    on, at_z = [], []
    zen = np.array([[0.0, 0.0, 1.0]])
    for g, (ix, p, q) in enumerate(groups):
        group_of[ix] = g
        on.append(element.position_field(p, q, freq, n))  # (2, n_freq, n_dir)
        at_z.append(element.position_field(p, q, freq, zen)[:, :, 0])  # (2, n_freq)
    on_a, z_a = np.array(on), np.array(at_z)  # (n_group, 2, n_freq, ...)
    return [ChannelFields(float(f), group_of, on_a[:, :, i], z_a[:, :, i])
            for i, f in enumerate(freq)]


@dataclass(frozen=True, eq=False)
class FieldChannelProblem(ChannelProblem):
    """Eq. fobj of one channel with a complex field per antenna (module docstring).

    Attributes (besides those of :class:`ChannelProblem`)
    ------------------------------------------------------
    bmat : ndarray, shape (4, n_pix, n_free)
        (Re E_theta, Im E_theta, Re E_phi, Im E_phi) = bmat theta + b0 on the pixels.
    b0 : ndarray, shape (4, n_pix)
    bz : ndarray, shape (4, n_free)
        The same at the zenith: bz theta + b0z.
    b0z : ndarray, shape (4,)
    """

    bmat: FloatArray
    b0: FloatArray
    bz: FloatArray
    b0z: FloatArray

    def beam(self, theta: FloatArray) -> FloatArray:
        """Normalised station beam P / P(zenith), shape (n_pix,) or (n_batch, n_pix)."""
        theta = np.asarray(theta, float)
        e = np.einsum("...f,cpf->...cp", theta, self.bmat) + self.b0
        ez = theta @ self.bz.T + self.b0z  # (..., 4)
        pz = np.einsum("...c,...c->...", ez, ez)
        return np.einsum("...cp,...cp->...p", e, e) / np.asarray(pz)[..., None]

    def jacobian(self, theta: FloatArray) -> FloatArray:
        """Analytic d r / d theta, shape (n_pix, n_free)."""
        theta = np.asarray(theta, float)
        e = np.einsum("f,cpf->cp", theta, self.bmat) + self.b0
        ez = self.bz @ theta + self.b0z
        pz = float(ez @ ez)
        ptil = np.einsum("cp,cp->p", e, e) / pz
        dp = 2.0 * np.einsum("cp,cpf->pf", e, self.bmat) / pz
        dpz = 2.0 * (ez @ self.bz) / pz
        return self.sqrt_omega[:, None] * (dp - ptil[:, None] * dpz[None, :])


def build_field_problem(layout: Layout, freq_mhz: float, pixels: PixelSet,
                        fields: ChannelFields, target: FloatArray) -> FieldChannelProblem:
    """Assemble :class:`FieldChannelProblem` for one channel.

    Parameters
    ----------
    layout : Layout
    freq_mhz : float
    pixels : PixelSet
    fields : ChannelFields
        On ``pixels.n``.
    target : ndarray, shape (n_pix,)

    Returns
    -------
    FieldChannelProblem
    """
    g2, g2z = fields.power_of(layout.reference)
    if not g2z > 0:
        raise InputError(f"design: the reference antenna's power at the zenith is {g2z} at "
                         f"{freq_mhz} MHz; the objective normalises to the zenith value")
    base = build_problem(layout, freq_mhz, pixels, g2, g2z, target)
    a = np.exp(1j * phases(layout, freq_mhz, pixels.n))  # (n_pix, n_ant)
    m, wf = layout.expansion(), layout.fixed()
    f_ant = fields.antenna_fields()  # (2, n_pix, n_ant)
    f_z = fields.zenith[fields.group_of].T  # (2, n_ant)
    bm, b0, bz, b0z = [], [], [], []
    for c in range(2):
        u = a * f_ant[c]
        um, uw = u @ m, u @ wf
        zm, zw = f_z[c] @ m, f_z[c] @ wf
        bm += [um.real, um.imag]
        b0 += [uw.real, uw.imag]
        bz += [zm.real, zm.imag]
        b0z += [zw.real, zw.imag]
    kw = {k: getattr(base, k) for k in base.__dataclass_fields__}
    return FieldChannelProblem(**kw, bmat=np.array(bm), b0=np.array(b0), bz=np.array(bz),
                               b0z=np.array(b0z))


def mirror_asymmetry(element: Any, layout: Layout, freq_mhz: float, n: FloatArray,
                     seed: int = 0) -> float:
    """Largest relative mirror asymmetry of the beam of random symmetric weights.

    max over the directions and both mirrors of abs(P(M n) - P(n)) / max P, for weights
    drawn uniformly in [0.5, 1.5] (seeded) in the layout's parameterisation (mirror
    symmetric for ``grid`` and ``line``).

    Parameters
    ----------
    element : Beam with ``per_antenna_fields``
    layout : Layout
    freq_mhz : float
        The channel probed.
    n : ndarray, shape (n_dir, 3)
    seed : int

    Returns
    -------
    float
        0 for exactly symmetric fields; NEC round-off is about 1e-8.
    """
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0.5, 1.5, layout.n_free)
    n = np.asarray(n, float)
    beams = []
    for mirror in ((1, 1), (-1, 1), (1, -1)):
        nm = n * np.array([mirror[0], mirror[1], 1.0])
        fld = channel_fields(element, layout.x_m, layout.y_m, [freq_mhz], nm)[0]
        pix = PixelSet(n=nm, omega=np.ones(len(nm)))
        beams.append(build_field_problem(layout, freq_mhz, pix, fld, np.zeros(len(nm)))
                     .beam(theta))
    ref = beams[0]
    return float(max(np.max(np.abs(b - ref)) for b in beams[1:]) / np.max(ref))


def _baseline_weights(x_m: FloatArray, y_m: FloatArray, weights: FloatArray,
                      kept: np.ndarray) -> np.ndarray:
    """Q_ij = A(k_ij) / r(k_ij) on kept pairs (0 elsewhere), shape (n_ant, n_ant)."""
    x, y = np.asarray(x_m, float), np.asarray(y_m, float)
    dx = np.round(1000 * (x[:, None] - x[None, :])).astype(np.int64).ravel()
    dy = np.round(1000 * (y[:, None] - y[None, :])).astype(np.int64).ravel()
    _, inv = np.unique(np.stack([dx, dy], 1), axis=0, return_inverse=True)
    inv = inv.ravel()
    w = np.asarray(weights, float)
    a_k = np.bincount(inv, weights=np.outer(w, w).ravel())
    pair_kept = np.outer(kept, kept).ravel()
    r_k = np.bincount(inv, weights=pair_kept.astype(float), minlength=a_k.size)
    q = np.where(pair_kept & (r_k[inv] > 0), a_k[inv] / np.maximum(r_k[inv], 1.0), 0.0)
    return q.reshape(len(x), len(x))


def pruning_pattern_error(x_m: FloatArray, y_m: FloatArray, weights: FloatArray,
                          kept: np.ndarray, fields: list[ChannelFields],
                          pixels: PixelSet) -> FloatArray:
    """The pruning's error from unequal patterns: rms relative beam difference per channel.

    Parameters
    ----------
    x_m, y_m : ndarray, shape (n_ant,)
        Positions, m.
    weights : ndarray, shape (n_freq, n_ant)
        Real weights of each channel.
    kept : ndarray of bool, shape (n_ant,)
    fields : list of ChannelFields
        One per channel, on ``pixels.n``.
    pixels : PixelSet
        Directions and solid angles of the rms (the upper hemisphere).

    Returns
    -------
    ndarray, shape (n_freq,)
        eps = sqrt(sum Omega (P_corr - P_full)^2 / sum Omega P_full^2) (module docstring);
        0 to round-off for identical fields and complete coverage.
    """
    kept = np.asarray(kept, bool)
    out = np.empty(len(fields))
    lay = Layout(x_m=np.asarray(x_m, float), y_m=np.asarray(y_m, float), p=None, q=None,
                 kind="file", size=0, spacing_m=0.0, group=np.zeros(len(kept), np.int64),
                 symmetric=False)
    for i, fld in enumerate(fields):
        w = np.asarray(weights, float)[i]
        q = _baseline_weights(x_m, y_m, w, kept)
        a = np.exp(1j * phases(lay, fld.freq_mhz, pixels.n))
        u = a[None] * fld.antenna_fields()  # (2, n_pix, n_ant)
        full = (np.abs(u @ w) ** 2).sum(axis=0)
        corr = np.einsum("cpi,cpi->p", u, np.conj(u) @ q.T).real
        out[i] = np.sqrt(np.sum(pixels.omega * (corr - full) ** 2)
                         / np.sum(pixels.omega * full**2))
    return out
