"""Mutual coupling between antennas: N-port NEC structures, impedance matrices, terminations.

An :class:`NecArray` is N translated copies of one element structure (a
:class:`~eorinfer.beam.nec.NecModel`), each with one port: the element's feed segment. One NEC
solve (:func:`solve_array`) drives some ports with voltage sources and terminates the others in
a load impedance; it returns the port currents and, if asked, the far-field power gain.

Terminations
------------
A port is terminated across its terminals. On a port segment that is also the end of a
transmission line (the LPDA's feed, where the crossed boom line joins the shortest dipole) the
load is the line's shunt admittance 1/Z_L at that end, i.e. in parallel with the line and the
dipole gap, which is where the LNA sits. On a plain wire port (a dipole's gap) the load is a NEC
``LD`` card (type 4, series R + jX on the gap segment), the same thing there. A series ``LD``
on an LPDA's feed segment would instead sit in series with the top dipole alone, with the line
still across the gap: that is not a terminated port.

Impedance matrix
----------------
:func:`mutual_impedance_matrix` drives every port at once with the columns of
V = 1 + I (ones plus the identity: N independent excitations, all sources non-zero so that
each port current is read as V_i / Z_in,i from NEC), and returns Z = V I^-1 with I the matrix
of port currents. The closed form it is tested against is
:func:`induced_emf_mutual_impedance` (two parallel side-by-side half-wave dipoles with
sinusoidal currents; Kraus, *Antennas*, the induced-EMF method).

Every solve runs in a forked child (:func:`_call_stoppable`, the pattern of
:func:`eorinfer.beam.nec._solve_stoppable`) so that SIGINT / SIGTERM stop it at once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.nec import (
    _NO_GAIN_DB,
    GroundKind,
    NecLine,
    NecModel,
    NecWire,
    _check,
    call_stoppable,
    dataclass_fingerprint,
)
from eorinfer.errors import ConfigError, InputError

C_M_MHZ = 299.792458
"""Speed of light in m MHz (wavelength in m = C_M_MHZ / f in MHz)."""

ETA0_OHM = 376.730313668
"""Impedance of free space, ohm."""


@dataclass(frozen=True)
class NecArray:
    """N copies of an element structure, one port per copy.

    Attributes
    ----------
    wires : tuple of NecWire
    lines : tuple of NecLine
    ports : tuple of (int, int)
        (tag, segment) of each copy's port, shape (N,).
    ground : {'none', 'perfect'}
    positions_m : tuple of (float, float)
        (east, north) offset of each copy in m.
    """

    wires: tuple[NecWire, ...]
    lines: tuple[NecLine, ...]
    ports: tuple[tuple[int, int], ...]
    ground: GroundKind
    positions_m: tuple[tuple[float, float], ...]

    @property
    def n_ports(self) -> int:
        """Number of ports N."""
        return len(self.ports)

    def fingerprint(self) -> str:
        """SHA-256 (hex) of the structure and its ports."""
        return dataclass_fingerprint(self)


def replicate(element: NecModel, positions_m: FloatArray) -> NecArray:
    """Copies of ``element`` translated to ground positions.

    Parameters
    ----------
    element : NecModel
        The element, its port at ``(feed_tag, feed_segment)``.
    positions_m : ndarray, shape (N, 2)
        (east, north) offsets in m.

    Returns
    -------
    NecArray
        Copy i has the tags of ``element`` plus ``i * max_tag``.
    """
    pos = np.atleast_2d(np.asarray(positions_m, dtype=float))
    if pos.ndim != 2 or pos.shape[1] != 2 or pos.shape[0] < 1 or not np.all(np.isfinite(pos)):
        raise InputError(f"positions_m must have shape (N >= 1, 2) and be finite, got "
                         f"{pos.shape}")
    step = max(w.tag for w in element.wires)
    wires, lines, ports = [], [], []
    for i, (x, y) in enumerate(pos):
        off = i * step
        for w in element.wires:
            wires.append(NecWire(w.tag + off, w.n_segments,
                                 (w.start_m[0] + x, w.start_m[1] + y, w.start_m[2]),
                                 (w.end_m[0] + x, w.end_m[1] + y, w.end_m[2]), w.radius_m))
        for ln in element.lines:
            lines.append(NecLine(ln.tag1 + off, ln.seg1, ln.tag2 + off, ln.seg2, ln.z0_ohm,
                                 ln.crossed, ln.length_m, ln.shunt1_s, ln.shunt2_s))
        ports.append((element.feed_tag + off, element.feed_segment))
    return NecArray(tuple(wires), tuple(lines), tuple(ports), element.ground,
                    tuple((float(x), float(y)) for x, y in pos))


def _terminated_lines(arr: NecArray, loads: Mapping[int, complex]
                      ) -> tuple[list[NecLine], list[tuple[int, int, complex]]]:
    """Lines with the shunt loads added, and the (tag, seg, Z) of the loads that need an LD."""
    lines = list(arr.lines)
    ld = []
    for port, z in loads.items():
        tag, seg = arr.ports[port]
        y = 1.0 / complex(z)
        for j, ln in enumerate(lines):
            if (ln.tag2, ln.seg2) == (tag, seg):
                lines[j] = NecLine(ln.tag1, ln.seg1, ln.tag2, ln.seg2, ln.z0_ohm, ln.crossed,
                                   ln.length_m, ln.shunt1_s, ln.shunt2_s + y)
                break
            if (ln.tag1, ln.seg1) == (tag, seg):
                lines[j] = NecLine(ln.tag1, ln.seg1, ln.tag2, ln.seg2, ln.z0_ohm, ln.crossed,
                                   ln.length_m, ln.shunt1_s + y, ln.shunt2_s)
                break
        else:
            ld.append((tag, seg, complex(z)))
    return lines, ld


def _build(ctx: Any, arr: NecArray, freq_mhz: float, drive: Mapping[int, complex],
           loads: Mapping[int, complex]) -> None:
    """Geometry, ground, lines, loads, frequency and sources of one NEC context."""
    import necpp

    for w in arr.wires:
        _check(necpp.nec_wire(ctx, w.tag, w.n_segments, *w.start_m, *w.end_m, w.radius_m,
                              1.0, 1.0), f"wire {w.tag}")
    perfect = arr.ground == "perfect"
    _check(necpp.nec_geometry_complete(ctx, 1 if perfect else 0), "geometry")
    _check(necpp.nec_gn_card(ctx, 1 if perfect else -1, 0, 0, 0, 0, 0, 0, 0), "ground")
    lines, ld = _terminated_lines(arr, loads)
    for tag, seg, z in ld:
        _check(necpp.nec_ld_card(ctx, 4, tag, seg, seg, z.real, z.imag, 0.0), "load")
    for ln in lines:
        z0 = -ln.z0_ohm if ln.crossed else ln.z0_ohm
        _check(necpp.nec_tl_card(ctx, ln.tag1, ln.seg1, ln.tag2, ln.seg2, z0, ln.length_m,
                                 ln.shunt1_s.real, ln.shunt1_s.imag, ln.shunt2_s.real,
                                 ln.shunt2_s.imag), "transmission line")
    _check(necpp.nec_fr_card(ctx, 0, 1, float(freq_mhz), 0.0), "frequency")
    for port in _source_order(arr, drive):
        tag, seg = arr.ports[port]
        v = drive[port]
        _check(necpp.nec_ex_card(ctx, 0, tag, seg, 0, complex(v).real, complex(v).imag, 0, 0, 0,
                                 0), "excitation")


def _solve_array_here(arr: NecArray, freq_mhz: float, drive: Mapping[int, complex],
                      loads: Mapping[int, complex], theta: tuple[float, float, int] | None,
                      phi: tuple[float, float, int] | None
                      ) -> tuple[FloatArray | None, np.ndarray]:
    """One NEC solve in this process (see :func:`solve_array`)."""
    import necpp

    ctx = necpp.nec_create()
    try:
        _build(ctx, arr, freq_mhz, drive, loads)
        if theta is not None and phi is not None:
            (t0, dt, nt), (p0, dp, nphi) = theta, phi
            _check(necpp.nec_rp_card(ctx, 0, nt, nphi, 0, 0, 0, 0, t0, p0, dt, dp, 0.0, 0.0),
                   "radiation pattern")
            gain_db = np.array([[necpp.nec_gain(ctx, 0, i, j) for j in range(nphi)]
                                for i in range(nt)])
            gain: FloatArray | None = np.where(gain_db <= _NO_GAIN_DB, 0.0,
                                               10.0 ** (gain_db / 10.0))
        else:
            _check(necpp.nec_xq_card(ctx, 0), "execution")
            gain = None
        # source j of NEC's list is the j-th EX card (issued in segment order by _build)
        order = _source_order(arr, drive)
        z_in = {p: complex(necpp.nec_impedance_real_indexed(ctx, 0, j),
                           necpp.nec_impedance_imag_indexed(ctx, 0, j))
                for j, p in enumerate(order)}
    finally:
        necpp.nec_delete(ctx)
    currents = np.array([complex(drive[p]) / z_in[p] for p in drive])
    return gain, currents


def _source_order(arr: NecArray, drive: Mapping[int, complex]) -> list[int]:
    """The driven ports in NEC's segment order (the order of their EX cards)."""
    return sorted(drive, key=lambda p: _segment_rank(arr, p))


def _segment_rank(arr: NecArray, port: int) -> int:
    """Absolute segment number of a port (NEC numbers segments wire after wire)."""
    tag, seg = arr.ports[port]
    count = 0
    for w in arr.wires:
        if w.tag == tag:
            return count + seg
        count += w.n_segments
    raise InputError(f"port {port}: wire {tag} does not exist")


def solve_array(arr: NecArray, freq_mhz: float, drive: Mapping[int, complex],
                loads: Mapping[int, complex] | None = None,
                theta: tuple[float, float, int] | None = None,
                phi: tuple[float, float, int] | None = None
                ) -> tuple[FloatArray | None, np.ndarray]:
    """One NEC solve: some ports driven, some terminated, the rest open.

    Parameters
    ----------
    arr : NecArray
    freq_mhz : float
        Frequency in MHz.
    drive : mapping port -> complex
        Source voltage (V) of each driven port.
    loads : mapping port -> complex, optional
        Load impedance (ohm) of each terminated port (not a driven one).
    theta, phi : (start deg, step deg, count), optional
        Far-field grid; without it no pattern is computed.

    Returns
    -------
    gain : ndarray, shape (n_theta, n_phi), or None
        Linear power gain (relative to the input power of all sources).
    currents : ndarray of complex, shape (len(drive),)
        Port current (A) of each driven port, in the order of ``drive``.
    """
    loads = dict(loads or {})
    if not drive:
        raise InputError("solve_array needs at least one driven port")
    bad = [p for p in list(drive) + list(loads) if not 0 <= p < arr.n_ports]
    if bad or set(drive) & set(loads):
        raise InputError(f"solve_array: ports {sorted(set(drive) | set(loads))} must be "
                         f"distinct and within 0..{arr.n_ports - 1}")
    if any(complex(z) == 0 for z in loads.values()):
        raise ConfigError("load_ohm", 0, "a non-zero load impedance")
    return call_stoppable(_solve_array_here, arr, float(freq_mhz), dict(drive), loads,
                           theta, phi)


def _currents_here(arr: NecArray, freq_mhz: float, volts: np.ndarray) -> np.ndarray:
    """Port currents for each column of ``volts`` (N, M): one NEC context, one factorisation.

    Each excitation is a new set of EX cards followed by an XQ card; NEC keeps the factored
    matrix and replaces the sources, and result set m holds the m-th excitation.
    """
    import necpp

    n, m_count = volts.shape
    ctx = necpp.nec_create()
    cur = np.empty((n, m_count), dtype=complex)
    try:
        _build(ctx, arr, freq_mhz, {}, {})
        order = _source_order(arr, dict.fromkeys(range(n), 1.0))
        for m in range(m_count):
            for port in order:
                tag, seg = arr.ports[port]
                v = complex(volts[port, m])
                _check(necpp.nec_ex_card(ctx, 0, tag, seg, 0, v.real, v.imag, 0, 0, 0, 0),
                       "excitation")
            _check(necpp.nec_xq_card(ctx, 0), "execution")
            for j, port in enumerate(order):
                z = complex(necpp.nec_impedance_real_indexed(ctx, m, j),
                            necpp.nec_impedance_imag_indexed(ctx, m, j))
                cur[port, m] = volts[port, m] / z
    finally:
        necpp.nec_delete(ctx)
    return cur


def mutual_impedance_matrix(arr: NecArray, freq_mhz: float) -> np.ndarray:
    """The N-port impedance matrix Z (ohm) at the ports, Z = V I^-1.

    Parameters
    ----------
    arr : NecArray
    freq_mhz : float
        Frequency in MHz.

    Returns
    -------
    ndarray of complex, shape (N, N)
        Z_ij = V_i / I_j with every port but j open (reciprocity makes it symmetric).
    """
    n = arr.n_ports
    volts = np.ones((n, n)) + np.eye(n)
    cur = call_stoppable(_currents_here, arr, float(freq_mhz), volts)
    return volts @ np.linalg.inv(cur)


def terminated_currents(z_matrix: np.ndarray, driven: int, load_ohm: complex,
                        volts: complex = 1.0) -> np.ndarray:
    """Port currents with one port driven and every other port in ``load_ohm``.

    Solves (Z + Z_L (1 - e_d e_d^T)) I = V e_d.

    Parameters
    ----------
    z_matrix : ndarray of complex, shape (N, N)
        Impedance matrix in ohm.
    driven : int
        The driven port.
    load_ohm : complex
        Load of the other ports, ohm.
    volts : complex
        Source voltage, V.

    Returns
    -------
    ndarray of complex, shape (N,)
        Port currents in A.
    """
    z = np.array(z_matrix, dtype=complex)
    n = z.shape[0]
    z[np.arange(n), np.arange(n)] += load_ohm
    z[driven, driven] -= load_ohm
    rhs = np.zeros(n, dtype=complex)
    rhs[driven] = volts
    return np.linalg.solve(z, rhs)


def load_power_fraction(z_matrix: np.ndarray, driven: int, load_ohm: complex) -> float:
    """Power dissipated in the loads over the input power (one port driven, others loaded).

    Parameters
    ----------
    z_matrix : ndarray of complex, shape (N, N)
    driven : int
    load_ohm : complex

    Returns
    -------
    float
        sum_j |I_j|^2 Re Z_L / Re(V I_d^*), dimensionless.
    """
    cur = terminated_currents(z_matrix, driven, load_ohm)
    p_in = float(np.real(1.0 * np.conj(cur[driven])))
    others = np.delete(cur, driven)
    return float(np.sum(np.abs(others) ** 2) * np.real(load_ohm) / p_in)


def mismatch_efficiency(z_in_ohm: complex | np.ndarray, z_load_ohm: complex | np.ndarray
                        ) -> np.ndarray:
    """Fraction of the available power that crosses between an antenna and its LNA.

    4 R_in R_L / abs(Z_in + Z_L)^2, i.e. 1 - abs(Gamma)^2 with the power-wave reflection
    Gamma = (Z_in - conj(Z_L)) / (Z_in + Z_L) (for a real Z_L the usual
    (Z_in - Z_L) / (Z_in + Z_L)). NEC's gain is relative to the power delivered to the port;
    the realised gain is G times this factor.

    Parameters
    ----------
    z_in_ohm : complex or ndarray
        Antenna (embedded) input impedance, ohm.
    z_load_ohm : complex or ndarray
        LNA input impedance at the antenna terminals, ohm (broadcast against ``z_in_ohm``).

    Returns
    -------
    ndarray
        Dimensionless, in [0, 1]; 1 at the conjugate match.
    """
    zi = np.asarray(z_in_ohm, dtype=complex)
    zl = np.asarray(z_load_ohm, dtype=complex)
    return 4.0 * zi.real * zl.real / np.abs(zi + zl) ** 2


def dipole_pair(freq_mhz: float, spacing_lambda: float, radius_lambda: float = 1e-5,
                n_segments: int = 51) -> NecArray:
    """Two parallel half-wave dipoles side by side in free space (along x, offset in y).

    Parameters
    ----------
    freq_mhz : float
        Frequency at which each dipole is half a wavelength long, MHz.
    spacing_lambda : float
        Centre distance in wavelengths (> 0).
    radius_lambda : float
        Wire radius in wavelengths.
    n_segments : int
        Odd number of segments per dipole (the port is the middle one).

    Returns
    -------
    NecArray
    """
    from eorinfer.beam.nec import halfwave_dipole_model

    if not spacing_lambda > 0:
        raise ConfigError("spacing_lambda", spacing_lambda, "> 0")
    lam = C_M_MHZ / freq_mhz
    element = halfwave_dipole_model(freq_mhz, radius_lambda, n_segments)
    return replicate(element, np.array([[0.0, 0.0], [0.0, spacing_lambda * lam]]))


def dipole_pair_mutual_impedance(freq_mhz: float, spacing_lambda: float,
                                 radius_lambda: float = 1e-5, n_segments: int = 51) -> complex:
    """NEC mutual impedance Z_12 (ohm) of :func:`dipole_pair`."""
    return complex(mutual_impedance_matrix(dipole_pair(freq_mhz, spacing_lambda, radius_lambda,
                                                       n_segments), freq_mhz)[0, 1])


def induced_emf_mutual_impedance(spacing_lambda: float | FloatArray) -> np.ndarray:
    """Closed-form mutual impedance of two parallel side-by-side half-wave dipoles.

    With u0 = k d, u1 = k (sqrt(d^2 + l^2) + l), u2 = k (sqrt(d^2 + l^2) - l), l = lambda / 2:
    R_12 = eta / (4 pi) [2 Ci(u0) - Ci(u1) - Ci(u2)],
    X_12 = -eta / (4 pi) [2 Si(u0) - Si(u1) - Si(u2)] (sinusoidal currents, referred to the
    current maxima, i.e. the feeds).

    Parameters
    ----------
    spacing_lambda : float or ndarray
        Centre distance d in wavelengths (> 0).

    Returns
    -------
    ndarray of complex
        Z_12 in ohm, the shape of ``spacing_lambda``.
    """
    from scipy.special import sici

    d = np.asarray(spacing_lambda, dtype=float)
    if np.any(d <= 0):
        raise ConfigError("spacing_lambda", d.tolist(), "> 0")
    k, length = 2 * np.pi, 0.5
    root = np.sqrt(d**2 + length**2)
    (s0, c0), (s1, c1), (s2, c2) = (sici(k * d), sici(k * (root + length)),
                                    sici(k * (root - length)))
    pref = ETA0_OHM / (4 * np.pi)
    return pref * (2 * c0 - c1 - c2) - 1j * pref * (2 * s0 - s1 - s2)


__all__: Sequence[str] = ("NecArray", "replicate", "solve_array", "mutual_impedance_matrix",
                          "terminated_currents", "load_power_fraction", "mismatch_efficiency",
                          "dipole_pair",
                          "dipole_pair_mutual_impedance", "induced_emf_mutual_impedance")
