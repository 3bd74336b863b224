"""A station beam whose antennas carry errors: the instrument of the tolerance study.

For a beamformer with a receiver on every antenna the power pattern is
P = |g_el|^2 |sum_i g_i w_i (1 + sum_k c_ik b_k) e^{i k r_i.n}|^2 (g_i, c_ik and b_k from
:mod:`eorinfer.beam.antenna_errors`); for a pruned design measured in the correlation paradigm
(only the kept antennas have receivers, each baseline's correlation is the mean over its kept
pairs) P = |g_el|^2 sum_ij c_ij a_i conj(a_j) over kept antennas (:func:`pair_coupling`, whose
redundant-baseline groups are those of :func:`eorinfer.geometry.position_groups`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.antenna_errors import N_BASIS, InstrumentErrors, pattern_basis
from eorinfer.beam.base import Beam
from eorinfer.beam.station import StationBeam
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import C_LIGHT_M_S, position_groups


class StationLayout(Protocol):
    """What the perturbed beam reads of a design (a design product has all of it).

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    weights : ndarray, shape (n_freq, n_ant)
    x_m, y_m : ndarray, shape (n_ant,)
        Positions east / north in m.
    kept : ndarray of bool, shape (n_ant,)
    n_antennas : int
    """

    freq_mhz: FloatArray
    weights: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    kept: np.ndarray

    @property
    def n_antennas(self) -> int:
        """Number of antennas of the full layout."""


def pair_coupling(design: StationLayout, tol_m: float = 1e-6) -> FloatArray:
    """Correlation-paradigm coefficients c_ij = W(k_ij) / r(k_ij) between kept antennas.

    W(k) = sum over the ordered pairs (i, j) of the full layout with baseline vector k of
    w_i w_j, r(k) the number of *kept* ordered pairs with that vector (DESIGN.md,
    "Correlation paradigm"). With no errors sum_ij c_ij e^{i k (r_i - r_j).n} = |G_a|^2.

    Parameters
    ----------
    design : StationLayout
    tol_m : float
        Two baselines are the same vector when they agree to ``tol_m``.

    Returns
    -------
    ndarray, shape (n_freq, n_kept, n_kept)

    Raises
    ------
    InputError
        If the kept antennas miss a baseline vector of the full layout.
    """
    groups = position_groups(design.x_m, design.y_m, tol_m)
    inv, n_groups = groups.group, groups.n_groups
    kept = np.nonzero(np.asarray(design.kept, bool))[0]
    sub = inv[np.ix_(kept, kept)]
    r = np.bincount(sub.ravel(), minlength=n_groups)
    if np.any(r == 0):
        raise InputError(f"tolerance: the kept antennas miss {int(np.sum(r == 0))} baseline "
                         "vector(s) of the full layout (the correlation paradigm needs them all)")
    w = np.asarray(design.weights, float)
    coupling = np.empty((w.shape[0], kept.size, kept.size))
    for f, wf in enumerate(w):
        big_w = np.bincount(inv.ravel(), weights=np.outer(wf, wf).ravel(), minlength=n_groups)
        coupling[f] = big_w[sub] / r[sub]
    return coupling


class PerturbedStationBeam(Beam):
    """A station beam whose antennas carry :class:`InstrumentErrors`.

    Two instruments are modelled (``paradigm``):

    - ``beamformer``: every antenna has a receiver and the voltages are summed,
      P = |g_el|^2 |sum_i w_i g_i (1 + delta_i) e^{i k r_i.n}|^2;
    - ``correlation``: only the kept antennas of a pruned design have receivers; each
      baseline's correlation is the mean over its kept pairs, weighted by W(k) (DESIGN.md),
      P = |g_el|^2 sum_{i,j kept} c_ij a_i conj(a_j), a_i = g_i (1 + delta_i) e^{i k r_i.n}
      (:func:`pair_coupling`). ``auto`` picks ``correlation`` when the design was pruned.

    Both give exactly the design's beam |g_el|^2 |G_a|^2 without errors.

    Parameters
    ----------
    element : Beam
        Nominal element power pattern |g_el|^2.
    design : StationLayout
        Positions, per-channel weights and kept antennas (e.g. a design product).
    errors : InstrumentErrors
        Per-antenna errors for all antennas of ``design``.
    paradigm : {'auto', 'beamformer', 'correlation'}
    """

    def __init__(self, element: Beam, design: StationLayout, errors: InstrumentErrors,
                 paradigm: str = "auto") -> None:
        if errors.n_antennas != design.n_antennas:
            raise InputError(f"tolerance: errors for {errors.n_antennas} antennas, design has "
                             f"{design.n_antennas}")
        kept = np.asarray(design.kept, bool)
        if paradigm == "auto":
            paradigm = "beamformer" if kept.all() else "correlation"
        if paradigm not in ("beamformer", "correlation"):
            raise ConfigError("tolerance.paradigm", paradigm,
                              "'auto', 'beamformer' or 'correlation'")
        self.paradigm = paradigm
        self.element = element
        self.errors = errors
        self.freq_mhz = np.asarray(design.freq_mhz, float)
        weights = np.asarray(design.weights, float)
        gains = errors.complex_gains(self.freq_mhz)
        lo, hi = self.freq_mhz.min(), self.freq_mhz.max()
        self._x = (2 * (self.freq_mhz - lo) / (hi - lo) - 1) if hi > lo else 0 * self.freq_mhz
        self._base = StationBeam(element, design.x_m, design.y_m, weights, self.freq_mhz)
        self._pattern: list[StationBeam] = []
        if paradigm == "beamformer":
            self._base = StationBeam(element, design.x_m, design.y_m, weights * gains,
                                     self.freq_mhz)
            if errors.pattern is not None:
                for k in range(N_BASIS):
                    coef = (errors.pattern[0, k][None, :]
                            + self._x[:, None] * errors.pattern[1, k][None, :])
                    self._pattern.append(StationBeam(element, design.x_m, design.y_m,
                                                     weights * gains * coef, self.freq_mhz))
        else:
            idx = np.nonzero(kept)[0]
            self._coupling = pair_coupling(design)
            self._gains = gains[:, idx]
            self._xy = np.stack([np.asarray(design.x_m, float)[idx],
                                 np.asarray(design.y_m, float)[idx]])
            self._pert = None if errors.pattern is None else errors.pattern[:, :, idx]
        self.label = (f"perturbed station ({int(kept.sum())} of {design.n_antennas} antennas, "
                      f"{paradigm}) x [{element.label}]")

    def _correlation_power(self, freq: FloatArray, vec: FloatArray) -> FloatArray:
        fidx = self._base.channel_index(freq)
        k = 2 * np.pi * freq * 1e6 / C_LIGHT_M_S
        basis = pattern_basis(vec) if self._pert is not None else None
        out = np.empty((freq.size, vec.shape[0]))
        step = max(1, (1 << 20) // max(self._xy.shape[1], 1))
        for start in range(0, vec.shape[0], step):
            sl = slice(start, start + step)
            path = self._xy.T @ vec[sl, :2].T  # (n_kept, n_dir)
            for f, (kf, i) in enumerate(zip(k, fidx)):
                a = self._gains[i][:, None] * np.exp(1j * kf * path)
                if basis is not None:
                    coef = self._pert[0] + self._x[i] * self._pert[1]  # (N_BASIS, n_kept)
                    a = a * (1.0 + coef.T @ basis[:, sl])
                ca = self._coupling[i] @ np.conj(a)
                out[f, sl] = np.real(np.sum(a * ca, axis=0))
        return out

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """P = |g_el|^2 x (perturbed array response), shape (n_freq, n_dir)."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        vec = np.atleast_2d(np.asarray(n, dtype=float))
        if self.paradigm == "correlation":
            return self.element.power(freq, vec) * self._correlation_power(freq, vec)
        af = self._base.array_factor(freq, vec)
        if self._pattern:
            basis = pattern_basis(vec)
            for k, beam in enumerate(self._pattern):
                af = af + basis[k][None, :] * beam.array_factor(freq, vec)
        return self.element.power(freq, vec) * (af.real**2 + af.imag**2)
