"""Complex embedded far fields (E_theta, E_phi) of the antennas of an N-port NEC structure.

``necpp`` (:mod:`eorinfer.beam.nec`, :mod:`eorinfer.beam.coupling`) returns power gains only; a
station whose antennas have different patterns needs each antenna's complex field, which the
object interface of the same nec2++ engine, PyNEC (the ``coupling`` extra), returns. This module
is the only one that imports PyNEC; it builds the same structure as
:func:`eorinfer.beam.coupling.solve_array` (the same wires, ground, crossed feed lines and port
terminations).

Normalisation and phase convention
----------------------------------
The field of antenna j is F_j(n) = (F_theta, F_phi), in units of sqrt(gain): scaled so that
abs(F_theta)^2 + abs(F_phi)^2 is the power gain relative to the power delivered to port j (NEC's
gain, as :func:`eorinfer.beam.coupling.solve_array` returns it), i.e.
F = E sqrt(2 pi / (eta_NEC P_in)) with E NEC's far field (r E, the exp(-i k r) / r removed),
P_in = Re(V conj(I_j)) / 2 and eta_NEC = 376.7343092 ohm (nec2++'s free-space impedance,
measured here: NEC's gain over abs(E)^2 / P_in is 2 pi / eta_NEC to 1e-14 for LPDAs at 50, 75
and 100 MHz and for dipoles in free space).
NEC's time convention is exp(+i omega t), so an antenna at ground position r_i radiates
exp(+i k n . r_i) times its field referred to r_i; the fields returned here are referred to each
antenna's own ground point (x_j, y_j, 0), so that a station's array factor
exp(+i k (x_i n_x + y_i n_y)) (:mod:`eorinfer.beam.station`) completes them. NEC's phases use
its own speed of light, eta_NEC / mu_0 = 299.79564 m MHz (a displaced dipole's phase fits it;
299.792458 leaves 6.6e-4 rad at 30 m).

Mirror images
-------------
The LPDA's dipoles lie along x. A structure mirrored in x -> -x, built again from translated
(not mirrored) copies, is the mirror image of the original with every dipole's reference
direction reversed, i.e. driven with -1 V; y -> -y keeps the dipoles' direction. With theta-hat
and phi-hat of the mirrored direction M n equal to M theta-hat and -M phi-hat, the field of a
position whose neighbourhood is the mirror (s_x, s_y) of a class's is
F_pos(n) = (s_x F_theta,class(M n), s_y F_phi,class(M n)), M = diag(s_x, s_y, 1)
(:func:`mirror_field`; tested against positions computed on their own).

Driving each port in turn
-------------------------
On a port that ends a feed line (the LPDA's) the load is a shunt across the terminals; a 1 V
source across the same terminals fixes their voltage whatever shunt sits beside it, so the
antenna currents do not depend on whether the driven port also carries its load, and NEC's
source current is the antenna's plus V / Z_L. Every port is then loaded, the structure is
factored once, and the ports are driven one after the other (the antenna current is
I_src - V / Z_L). On a plain wire port (an ``LD`` card in series with the gap) that is not
true, and each driven port gets a context of its own, unloaded.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.coupling import NecArray, _terminated_lines, replicate
from eorinfer.beam.lpda import PatternCache
from eorinfer.beam.nec import NecModel, NecPattern, call_stoppable, interpolate_pattern
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.io import atomic_write_bytes

NEC_ETA_OHM = 376.7343091815
"""nec2++'s impedance of free space, ohm: its gain is 2 pi abs(E)^2 / (eta P_in) (measured)."""

NEC_C_M_MHZ = NEC_ETA_OHM / (0.4 * np.pi)
"""nec2++'s speed of light, m MHz (eta / mu_0 = 299.79564; the phases of its far fields)."""

FIELD_CACHE_FORMAT = 1


@dataclass(frozen=True)
class NecField:
    """Complex far fields of driven ports on a regular (theta, phi) grid, one channel.

    Attributes
    ----------
    freq_mhz : float
        Channel, MHz.
    theta_deg : ndarray, shape (n_theta,)
        Zenith angles, deg (uniform).
    phi_deg : ndarray, shape (n_phi,)
        Azimuths from east towards north, deg (uniform).
    e_theta, e_phi : ndarray of complex, shape (n_port, n_theta, n_phi)
        Field of each driven port in sqrt(gain), referred to its own ground point (module
        docstring).
    impedance_ohm : ndarray of complex, shape (n_port,)
        Embedded input impedance of each driven port (the others in their loads), ohm.
    ports : tuple of int
        The driven ports, shape (n_port,).
    """

    freq_mhz: float
    theta_deg: FloatArray
    phi_deg: FloatArray
    e_theta: np.ndarray
    e_phi: np.ndarray
    impedance_ohm: np.ndarray
    ports: tuple[int, ...]

    def gain(self) -> FloatArray:
        """Power gain abs(F_theta)^2 + abs(F_phi)^2, shape (n_port, n_theta, n_phi)."""
        return np.abs(self.e_theta) ** 2 + np.abs(self.e_phi) ** 2


def pynec_available() -> bool:
    """True when PyNEC (the ``coupling`` extra) imports."""
    try:
        import PyNEC  # noqa: F401
    except ImportError:
        return False
    return True


def _pynec() -> Any:
    try:
        import PyNEC
    except ImportError:
        raise ConfigError("beam.element", "embedded (complex fields)",
                          "an installed PyNEC: pip install 'eorinfer[coupling]'") from None
    return PyNEC


def _build(ctx: Any, arr: NecArray, freq_mhz: float, loads: dict[int, complex]) -> None:
    """Wires, ground, loaded lines, LD loads and frequency of one PyNEC context."""
    geo = ctx.get_geometry()
    for w in arr.wires:
        geo.wire(w.tag, w.n_segments, *w.start_m, *w.end_m, w.radius_m, 1.0, 1.0)
    perfect = arr.ground == "perfect"
    ctx.geometry_complete(1 if perfect else 0)
    ctx.gn_card(1 if perfect else -1, 0, 0, 0, 0, 0, 0, 0)
    lines, ld = _terminated_lines(arr, loads)
    for tag, seg, z in ld:
        ctx.ld_card(4, tag, seg, seg, z.real, z.imag, 0.0)
    for ln in lines:
        z0 = -ln.z0_ohm if ln.crossed else ln.z0_ohm
        ctx.tl_card(ln.tag1, ln.seg1, ln.tag2, ln.seg2, z0, ln.length_m, ln.shunt1_s.real,
                    ln.shunt1_s.imag, ln.shunt2_s.real, ln.shunt2_s.imag)
    ctx.fr_card(0, 1, float(freq_mhz), 0.0)


def _line_end_ports(arr: NecArray) -> set[int]:
    """Ports whose segment ends a feed line (a load there is a shunt across the terminals)."""
    ends = {(ln.tag1, ln.seg1) for ln in arr.lines} | {(ln.tag2, ln.seg2) for ln in arr.lines}
    return {i for i, p in enumerate(arr.ports) if p in ends}


def _excite(ctx: Any, arr: NecArray, port: int, index: int, theta: tuple[float, float, int],
            phi: tuple[float, float, int]) -> tuple[np.ndarray, np.ndarray, complex]:
    """1 V on ``port``, a pattern, and (E_theta, E_phi) (n_theta, n_phi) and the source current."""
    tag, seg = arr.ports[port]
    (t0, dt, nt), (p0, dp, nphi) = theta, phi
    ctx.ex_card(0, tag, seg, 0, 1.0, 0.0, 0, 0, 0, 0)
    ctx.rp_card(0, nt, nphi, 0, 0, 0, 0, t0, p0, dt, dp, 0.0, 0.0)
    rp = ctx.get_radiation_pattern(index)
    # PyNEC lists the field components phi after phi, theta varying fastest
    e_t = np.asarray(rp.get_e_theta(), dtype=complex).reshape(nphi, nt).T
    e_p = np.asarray(rp.get_e_phi(), dtype=complex).reshape(nphi, nt).T
    current = complex(ctx.get_input_parameters(index).get_current()[0])
    return e_t, e_p, current


def _fields_here(arr: NecArray, freq_mhz: float, driven: tuple[int, ...], load_ohm: complex,
                 theta: tuple[float, float, int], phi: tuple[float, float, int]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fields of :func:`array_fields`, in this process (raw NEC E, antenna currents)."""
    pynec = _pynec()
    shared = set(driven) <= _line_end_ports(arr) or arr.n_ports == 1
    e_t, e_p, cur = [], [], []
    ctx = None
    for m, port in enumerate(driven):
        if shared and ctx is None:
            ctx = pynec.nec_context()
            _build(ctx, arr, freq_mhz, dict.fromkeys(range(arr.n_ports), load_ohm)
                   if arr.n_ports > 1 else {})
        if not shared:
            ctx = pynec.nec_context()
            _build(ctx, arr, freq_mhz, {i: load_ohm for i in range(arr.n_ports) if i != port})
        et, ep, i_src = _excite(ctx, arr, port, m if shared else 0, theta, phi)
        if shared and arr.n_ports > 1:
            i_src -= 1.0 / load_ohm  # the driven port's own shunt load
        e_t.append(et)
        e_p.append(ep)
        cur.append(i_src)
    return np.array(e_t), np.array(e_p), np.array(cur)


def _grid(values: FloatArray, name: str) -> tuple[float, float, int]:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise InputError(f"{name} must be a 1-d array of >= 2 angles")
    step = float(v[1] - v[0])
    if step <= 0 or not np.allclose(np.diff(v), step, rtol=0, atol=1e-9):
        raise InputError(f"{name} must be uniformly spaced and increasing")
    return float(v[0]), step, int(v.size)


def array_fields(arr: NecArray, freq_mhz: float, load_ohm: complex, theta_deg: FloatArray,
                 phi_deg: FloatArray, driven: Sequence[int] | None = None) -> NecField:
    """Complex far field of each driven port, the other ports in ``load_ohm`` (PyNEC).

    Parameters
    ----------
    arr : NecArray
        The structure (:func:`eorinfer.beam.coupling.replicate`).
    freq_mhz : float
        Channel, MHz.
    load_ohm : complex
        Termination of every undriven port, ohm (Re > 0; unused for one port).
    theta_deg, phi_deg : ndarray
        Uniform grid, deg (theta within [0, 90] over a ground).
    driven : sequence of int, optional
        Ports driven one at a time (default: every port).

    Returns
    -------
    NecField
        ``e_theta`` / ``e_phi`` of shape (n_driven, n_theta, n_phi).
    """
    ports = tuple(range(arr.n_ports)) if driven is None else tuple(int(p) for p in driven)
    if not ports or any(not 0 <= p < arr.n_ports for p in ports):
        raise InputError(f"array_fields: driven ports {ports} must lie within "
                         f"0..{arr.n_ports - 1}")
    z_l = complex(load_ohm)
    if arr.n_ports > 1 and not (np.isfinite(z_l) and z_l.real > 0):
        raise ConfigError("beam.embedded_load_ohm", load_ohm, "a load with resistance > 0 ohm")
    theta, phi = _grid(theta_deg, "theta_deg"), _grid(phi_deg, "phi_deg")
    _pynec()  # a missing PyNEC is a one-line ConfigError here, not in the forked child
    e_t, e_p, cur = call_stoppable(_fields_here, arr, float(freq_mhz), ports, z_l, theta, phi)
    p_in = 0.5 * np.real(np.conj(cur))  # V = 1
    scale = np.sqrt(2.0 * np.pi / (NEC_ETA_OHM * p_in))
    th = np.radians(np.asarray(theta_deg, float))[:, None]
    ph = np.radians(np.asarray(phi_deg, float))[None, :]
    k = 2.0 * np.pi * float(freq_mhz) / NEC_C_M_MHZ
    shift = []
    for p in ports:  # refer each field to its own antenna's ground point
        x, y = arr.positions_m[p]
        shift.append(np.exp(-1j * k * np.sin(th) * (x * np.cos(ph) + y * np.sin(ph))))
    factor = scale[:, None, None] * np.array(shift)
    return NecField(freq_mhz=float(freq_mhz), theta_deg=np.asarray(theta_deg, float),
                    phi_deg=np.asarray(phi_deg, float), e_theta=e_t * factor,
                    e_phi=e_p * factor, impedance_ohm=1.0 / cur, ports=ports)


def element_field(model: NecModel, freq_mhz: float, theta_deg: FloatArray,
                  phi_deg: FloatArray) -> NecField:
    """Complex far field of one isolated element (its 1 V feed), shape (1, n_theta, n_phi)."""
    return array_fields(replicate(model, np.zeros((1, 2))), freq_mhz, 1.0, theta_deg, phi_deg)


def mirror_field(e_theta: np.ndarray, e_phi: np.ndarray, sx: int, sy: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The field of the (s_x, s_y) mirror image of a structure on a full-azimuth grid.

    Parameters
    ----------
    e_theta, e_phi : ndarray of complex, shape (..., n_theta, n_phi)
        Field on phi running uniformly from 0 to 360 deg inclusive.
    sx, sy : {1, -1}
        Mirror in x (east) and in y (north).

    Returns
    -------
    (ndarray, ndarray)
        (s_x F_theta(M n), s_y F_phi(M n)) on the same grid (module docstring).
    """
    n_phi = e_theta.shape[-1]
    if (n_phi - 1) % 2:
        raise InputError("mirror_field needs an even number of azimuth steps over 360 deg")
    j = np.arange(n_phi)
    # phi -> 180 - phi (x mirror) and phi -> -phi (y mirror) on the 0..360 grid
    if sx == -1 and sy == -1:
        idx = (j + (n_phi - 1) // 2) % (n_phi - 1)
    elif sx == -1:
        idx = ((n_phi - 1) // 2 - j) % (n_phi - 1)
    elif sy == -1:
        idx = (-j) % (n_phi - 1)
    else:
        return e_theta, e_phi
    return sx * e_theta[..., idx], sy * e_phi[..., idx]


def interpolate_field(theta_deg: FloatArray, phi_deg: FloatArray, e_theta: np.ndarray,
                      e_phi: np.ndarray, n: FloatArray) -> np.ndarray:
    """Bilinear interpolation (real and imaginary parts) of fields to unit directions.

    Parameters
    ----------
    theta_deg, phi_deg : ndarray
        The grid (phi from 0 to 360 deg inclusive).
    e_theta, e_phi : ndarray of complex, shape (n_freq, n_theta, n_phi)
    n : ndarray, shape (n_dir, 3)
        Unit vectors (east, north, up).

    Returns
    -------
    ndarray of complex, shape (2, n_freq, n_dir)
        (F_theta, F_phi); zero at and below the horizon.
    """
    n = np.asarray(n, dtype=float)
    out = []
    for comp in (e_theta, e_phi):
        pat = NecPattern(freq_mhz=np.zeros(comp.shape[0]), theta_deg=np.asarray(theta_deg),
                         phi_deg=np.asarray(phi_deg), gain=comp,
                         impedance_ohm=np.zeros(comp.shape[0], complex))
        out.append(np.where(n[None, :, 2] > 0, interpolate_pattern(pat, n), 0.0))
    return np.array(out)


class FieldCache(PatternCache):
    """Disk cache of complex fields (files ``fld-<key>.npz`` in the NEC cache folder)."""

    def field_key(self, arr: NecArray, driven: int, load_ohm: complex, element_hash: str,
                  theta_deg: FloatArray, phi_deg: FloatArray, freq_mhz: float) -> str:
        """SHA-256 of everything a field depends on (structure, port, load, grid, channel)."""
        text = "|".join(["field", arr.fingerprint(), str(driven), repr(complex(load_ohm)),
                         element_hash, np.asarray(theta_deg, float).tobytes().hex(),
                         np.asarray(phi_deg, float).tobytes().hex(), repr(float(freq_mhz)),
                         str(FIELD_CACHE_FORMAT)])
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def path(self, key: str) -> Path:
        """File of one cache entry."""
        return self.directory / f"fld-{key}.npz"

    def load_field(self, key: str) -> tuple[np.ndarray, np.ndarray, complex] | None:
        """(F_theta, F_phi, Z_in) of a cached field, or None."""
        p = self.path(key)
        if not p.is_file():
            return None
        try:
            with np.load(p) as data:
                return (data["e_theta"].astype(complex), data["e_phi"].astype(complex),
                        complex(data["impedance_ohm"]))
        except (OSError, ValueError, KeyError):
            return None

    def store_field(self, key: str, e_theta: np.ndarray, e_phi: np.ndarray,
                    impedance: complex) -> None:
        """Write one field atomically."""
        buf = io.BytesIO()
        np.savez(buf, e_theta=e_theta, e_phi=e_phi, impedance_ohm=np.complex128(impedance))
        atomic_write_bytes(self.path(key), buf.getvalue())


__all__: Sequence[str] = ("NEC_ETA_OHM", "NEC_C_M_MHZ", "NecField", "pynec_available",
                          "array_fields", "element_field", "mirror_field", "interpolate_field",
                          "FieldCache")
