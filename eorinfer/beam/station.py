"""Station beam of a beamformed array: P = |g|^2 |G_a|^2 (Gu et al. 2023, Eq. P_sta).

G_a(n, nu) = sum_i w_i(nu) exp(i 2 pi (x_i n_x + y_i n_y) / lambda) for antennas at
(x_i, y_i) (m, east and north of the centre) on the ground plane; |g|^2 is the element power
pattern. Weights are chosen per channel by exact frequency match with the design.

Two evaluation paths give the same numbers: a general one, a (1, A) x (A, P) product of the
weights with the complex phases of each channel (chunked over directions to bound memory),
and, for antennas on a regular square lattice (the paper's grid), a separable one,
exp(i k d (p n_x + q n_y)) = exp(i k d p n_x) exp(i k d q n_y), which needs s^2 P
multiplications in a matrix product but only 2 s P complex exponentials per channel.

A pattern per antenna
---------------------
An element with ``per_antenna_fields`` (the embedded LPDA of :mod:`eorinfer.beam.embedded`,
``beam.element = "embedded"`` with ``embedded_k > 1``) gives each antenna its own complex
field F_i = (F_theta, F_phi), referred to its own position. The station beam is then
P = abs(sum_i w_i a_i F_theta,i)^2 + abs(sum_i w_i a_i F_phi,i)^2 with a_i the phase
exp(i k (x_i n_x + y_i n_y)); antennas that share a field (the element's ``antenna_groups``:
one neighbourhood class and mirror) are summed first, so the cost is one array factor per group.
With equal fields it is abs(F)^2 abs(G_a)^2, the formula above.
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.errors import InputError
from eorinfer.geometry import C_LIGHT_M_S

FREQ_MATCH_MHZ = 1e-6
_CHUNK_ELEMENTS = 1 << 21
_RESEED = 16


class StationBeam(Beam):
    """Beam of a weighted array of identical elements.

    Parameters
    ----------
    element : Beam
        Element power pattern |g|^2.
    x_m, y_m : ndarray, shape (n_ant,)
        Antenna positions east and north of the array centre in m.
    weights : ndarray, shape (n_freq_w, n_ant)
        Complex or real weight of each antenna per design channel.
    freq_mhz : ndarray, shape (n_freq_w,)
        Design channels in MHz.
    label : str, optional
        Description for outputs.
    use_lattice : bool
        Use the separable evaluation when the antennas sit on a square lattice.
    per_antenna : bool
        Give each antenna its own complex field when the element has ``per_antenna_fields``
        (module docstring); False uses ``element.power`` for every antenna.
    """

    def __init__(self, element: Beam, x_m: FloatArray, y_m: FloatArray, weights: FloatArray,
                 freq_mhz: FloatArray, label: str | None = None,
                 use_lattice: bool = True, *, per_antenna: bool = True) -> None:
        self.element = element
        self.x_m = np.asarray(x_m, dtype=float).ravel()
        self.y_m = np.asarray(y_m, dtype=float).ravel()
        self.weights = np.atleast_2d(np.asarray(weights))
        self.freq_mhz = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        n_ant = self.x_m.size
        if self.y_m.shape != (n_ant,):
            raise InputError(f"station beam: y_m has {self.y_m.size} antennas, x_m {n_ant}")
        if self.weights.shape != (self.freq_mhz.size, n_ant):
            raise InputError(f"station beam: weights have shape {self.weights.shape}, expected "
                             f"(n_freq, n_ant) = ({self.freq_mhz.size}, {n_ant})")
        if not np.all(np.isfinite(self.weights)):
            raise InputError("station beam: weights contain NaN or inf")
        self.label = label or f"station of {n_ant} antennas x [{element.label}]"
        self._lattice = _lattice(self.x_m, self.y_m) if use_lattice else None
        self._groups: list[tuple[int, int, StationBeam]] | None = None
        if per_antenna and getattr(element, "per_antenna_fields", False):
            self._groups = [
                (p, q, StationBeam(element, self.x_m[ix], self.y_m[ix], self.weights[:, ix],
                                   self.freq_mhz, use_lattice=use_lattice, per_antenna=False))
                for ix, p, q in element.antenna_groups(self.x_m, self.y_m)]  # type: ignore[attr-defined]
            self.label += f"; a complex embedded field per antenna ({len(self._groups)} groups)"

    @classmethod
    def from_design(cls, design: object, element: Beam, *, kept_only: bool = False
                    ) -> StationBeam:
        """A station beam from a design product or a ``design.nc`` path.

        Parameters
        ----------
        design : DesignProduct or path
            Weights, positions and channels (:mod:`eorinfer.products.design`).
        element : Beam
            Element power pattern.
        kept_only : bool
            Zero the weights of antennas the baseline pruning removed. (The beam of the
            correlation paradigm equals that of the full array, so the default keeps all.)

        Returns
        -------
        StationBeam
        """
        from eorinfer.products.design import DesignProduct, read_design

        product = design if isinstance(design, DesignProduct) else read_design(design)
        weights = np.asarray(product.weights)
        if kept_only:
            weights = np.where(np.asarray(product.kept, bool)[None, :], weights, 0.0)
        return cls(element, product.x_m, product.y_m, weights, product.freq_mhz,
                   label=f"station {product.layout} ({product.n_antennas} antennas, "
                         f"{product.optimizer or 'weights'}) x [{element.label}]")

    def channel_index(self, freq_mhz: FloatArray) -> np.ndarray:
        """Index of each requested frequency among the design channels.

        Raises
        ------
        InputError
            If a requested channel is not in the design (to within 1e-6 MHz).
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        diff = np.abs(freq[:, None] - self.freq_mhz[None, :])
        idx = np.argmin(diff, axis=1)
        missing = freq[diff[np.arange(freq.size), idx] > FREQ_MATCH_MHZ]
        if missing.size:
            raise InputError(f"station beam: channel(s) {missing.tolist()} MHz are not in the "
                             f"design, which has {self.freq_mhz.size} channels from "
                             f"{self.freq_mhz.min():g} to {self.freq_mhz.max():g} MHz")
        return idx

    def array_factor(self, freq_mhz: FloatArray, n: FloatArray) -> np.ndarray:
        """Complex array factor G_a.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz (each must be a design channel).
        n : ndarray, shape (n_dir, 3)
            Unit direction vectors (east, north, up).

        Returns
        -------
        ndarray of complex, shape (n_freq, n_dir)
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        vec = np.atleast_2d(np.asarray(n, dtype=float))
        idx = self.channel_index(freq)
        out = np.empty((freq.size, vec.shape[0]), dtype=complex)
        k = 2 * np.pi * freq * 1e6 / C_LIGHT_M_S
        if self._lattice is not None:
            self._lattice_af(out, k, idx, vec)
        else:
            self._general_af(out, k, idx, vec)
        return out

    def _general_af(self, out: np.ndarray, k: FloatArray, idx: np.ndarray,
                    vec: FloatArray) -> None:
        step = max(1, _CHUNK_ELEMENTS // max(self.x_m.size, 1))
        dk = np.diff(k)
        uniform = k.size > 2 and np.allclose(dk, dk[0], rtol=1e-12, atol=0.0)
        for start in range(0, vec.shape[0], step):
            sl = slice(start, start + step)
            path = self.x_m[:, None] * vec[None, sl, 0] + self.y_m[:, None] * vec[None, sl, 1]
            if not uniform:
                for f, (kf, i) in enumerate(zip(k, idx)):
                    out[f, sl] = self.weights[i] @ np.exp(1j * kf * path)
                continue
            # equally spaced channels: exp(i k_{f+1} D) = exp(i k_f D) exp(i dk D), one complex
            # multiplication per element instead of an exponential; re-seeded exactly every
            # _RESEED channels so rounding cannot accumulate
            phase_step = np.exp(1j * dk[0] * path)
            for f, i in enumerate(idx):
                if f % _RESEED == 0:
                    phases = np.exp(1j * k[f] * path)
                else:
                    phases *= phase_step
                out[f, sl] = self.weights[i] @ phases

    def _lattice_af(self, out: np.ndarray, k: FloatArray, idx: np.ndarray,
                    vec: FloatArray) -> None:
        d, p_vals, q_vals, p_idx, q_idx = self._lattice
        real = not np.iscomplexobj(self.weights) or not np.any(self.weights.imag)
        w_grid = np.zeros((self.weights.shape[0], q_vals.size, p_vals.size),
                          dtype=float if real else complex)
        w_grid[:, q_idx, p_idx] = self.weights.real if real else self.weights
        step = max(1, _CHUNK_ELEMENTS // max(p_vals.size, q_vals.size, 1))
        for start in range(0, vec.shape[0], step):
            sl = slice(start, start + step)
            n_sl = vec[sl].shape[0]
            for f, (kf, i) in enumerate(zip(k, idx)):
                u = _integer_powers(np.exp(1j * kf * d * vec[sl, 0]), p_vals)
                v = _integer_powers(np.exp(1j * kf * d * vec[sl, 1]), q_vals)
                if real:  # one real matrix product on [Re u | Im u] (2-5x faster than complex)
                    a = w_grid[i] @ np.concatenate([u.real, u.imag], axis=1)
                    wu = a[:, :n_sl] + 1j * a[:, n_sl:]
                else:
                    wu = w_grid[i] @ u
                out[f, sl] = np.einsum("qs,qs->s", v, wu)

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """P = |g|^2 |G_a|^2, shape (n_freq, n_dir); see :meth:`Beam.power`."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        vec = np.atleast_2d(np.asarray(n, dtype=float))
        if self._groups is not None:
            return self._field_power(freq, vec)
        af = self.array_factor(freq, vec)
        return self.element.power(freq, vec) * (af.real**2 + af.imag**2)

    def _field_power(self, freq: FloatArray, vec: FloatArray) -> FloatArray:
        """abs(sum_g F_g AF_g)^2 over both field components, a few channels at a time."""
        assert self._groups is not None
        self.channel_index(freq)
        out = np.empty((freq.size, vec.shape[0]))
        step = max(1, _CHUNK_ELEMENTS // max(vec.shape[0] * len(self._groups), 1))
        for start in range(0, freq.size, step):
            fs = freq[start:start + step]
            e = np.zeros((2, fs.size, vec.shape[0]), dtype=complex)
            for p, q, sub in self._groups:
                field = self.element.position_field(p, q, fs, vec)  # type: ignore[attr-defined]
                e += field * sub.array_factor(fs, vec)[None]
            out[start:start + step] = (e.real**2 + e.imag**2).sum(axis=0)
        return out


def _integer_powers(base: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """base**m for integer exponents m, shape (n_exp, n), by repeated multiplication.

    ``base`` has unit modulus, so negative powers are complex conjugates.
    """
    m_max = int(np.max(np.abs(exponents)))
    table = np.empty((m_max + 1, base.size), dtype=complex)
    table[0] = 1.0
    for m in range(1, m_max + 1):
        table[m] = table[m - 1] * base
    ints = exponents.astype(int)
    out = table[np.abs(ints)]
    neg = ints < 0
    out[neg] = np.conj(out[neg])
    return out


def _lattice(x_m: FloatArray, y_m: FloatArray) -> tuple | None:
    """(d, p values, q values, p index, q index) if the antennas sit on a square lattice."""
    coords = np.concatenate([x_m, y_m])
    nonzero = np.abs(coords[np.abs(coords) > 1e-9])
    if nonzero.size == 0:
        return None
    d = float(nonzero.min())
    p, q = x_m / d, y_m / d
    if not (np.allclose(p, np.round(p), atol=1e-9) and np.allclose(q, np.round(q), atol=1e-9)):
        return None
    p_vals, p_idx = np.unique(np.round(p).astype(int), return_inverse=True)
    q_vals, q_idx = np.unique(np.round(q).astype(int), return_inverse=True)
    if p_vals.size * q_vals.size > 4 * x_m.size:  # sparse lattice: the general path is cheaper
        return None
    pair = q_idx * p_vals.size + p_idx
    if np.unique(pair).size != pair.size:
        return None
    return d, p_vals, q_vals, p_idx, q_idx
