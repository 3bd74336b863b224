"""A thin wrapper around the ``necpp`` engine (NEC-2 method of moments).

Only this module talks to ``necpp``. A structure is described by plain frozen records
(:class:`NecWire`, :class:`NecLine`, :class:`NecModel`); :func:`compute_pattern` builds one NEC
context per frequency, excites the feed segment with a 1 V source, and reads the power gain on a
regular (theta, phi) grid.

Angle conventions
-----------------
NEC measures theta from +z and phi from +x towards +y. eorinfer puts x east, y north and z up
(:mod:`eorinfer.geometry`), so NEC's (theta, phi) are exactly the zenith angle and the azimuth
from east towards north used by the HEALPix topocentric grid; no remapping is needed as long as
the structure is built in (east, north, up) coordinates.

Gains are power gains relative to an isotropic radiator (NEC's ``D = 0``: relative to the input
power, so ohmic and ground losses are included, mismatch is not); NEC's ``-999.99 dB`` (no field,
e.g. on a perfect ground at the horizon) becomes a linear gain of 0.

Stopping
--------
One NEC solve is a single C call that holds the GIL for seconds on a fine structure or grid,
during which Python cannot act on SIGINT / SIGTERM. Where ``fork`` exists, each frequency is
therefore solved in a forked child process (:func:`_solve_stoppable`) while this process waits
on a pipe, where a signal interrupts it at once; the child is then killed. The numbers are the
same (the same code runs in the child).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError

GroundKind = Literal["none", "perfect"]
_NO_GAIN_DB = -999.0


def dataclass_fingerprint(obj: Any) -> str:
    """SHA-256 (hex) of a dataclass's fields as sorted JSON (complex numbers as [re, im])."""
    def _default(value: Any) -> Any:
        if isinstance(value, complex):
            return [value.real, value.imag]
        raise TypeError(type(value).__name__)

    text = json.dumps(asdict(obj), sort_keys=True, default=_default)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class NecWire:
    """A straight wire (NEC ``GW`` card).

    Attributes
    ----------
    tag : int
        Tag number (>= 1) used to address its segments.
    n_segments : int
        Number of segments.
    start_m, end_m : tuple of 3 float
        End points (east, north, up) in m.
    radius_m : float
        Wire radius in m.
    """

    tag: int
    n_segments: int
    start_m: tuple[float, float, float]
    end_m: tuple[float, float, float]
    radius_m: float


@dataclass(frozen=True)
class NecLine:
    """A non-radiating transmission line between two segments (NEC ``TL`` card).

    Attributes
    ----------
    tag1, seg1, tag2, seg2 : int
        The two segments it connects (segment numbers count from 1 along each wire).
    z0_ohm : float
        Characteristic impedance in ohm (> 0).
    crossed : bool
        True for a line with a 180 degree phase reversal (NEC: negative Z0).
    length_m : float
        Electrical length in m; 0 means the straight distance between the segments.
    shunt1_s, shunt2_s : complex
        Shunt admittances at the two ends in siemens.
    """

    tag1: int
    seg1: int
    tag2: int
    seg2: int
    z0_ohm: float
    crossed: bool = False
    length_m: float = 0.0
    shunt1_s: complex = 0j
    shunt2_s: complex = 0j


@dataclass(frozen=True)
class NecModel:
    """A wire structure with its feed, feed network and ground.

    Attributes
    ----------
    wires : tuple of NecWire
    feed_tag, feed_segment : int
        Segment carrying the 1 V voltage source.
    lines : tuple of NecLine
        Transmission lines (the feed network).
    ground : {'none', 'perfect'}
        Free space, or a perfectly conducting ground plane at z = 0.
    """

    wires: tuple[NecWire, ...]
    feed_tag: int
    feed_segment: int
    lines: tuple[NecLine, ...] = ()
    ground: GroundKind = "none"

    def __post_init__(self) -> None:
        if not self.wires:
            raise InputError("NecModel needs at least one wire")
        if self.ground not in ("none", "perfect"):
            raise ConfigError("ground", self.ground, "'none' or 'perfect'")
        segs = {w.tag: w.n_segments for w in self.wires}
        if len(segs) != len(self.wires):
            raise InputError("NecModel: wire tags must be unique")
        for w in self.wires:
            if w.n_segments < 1 or w.radius_m <= 0:
                raise InputError(f"NecModel: wire {w.tag} needs n_segments >= 1 and radius > 0")
            if self.ground == "perfect" and min(w.start_m[2], w.end_m[2]) < 0:
                raise InputError(f"NecModel: wire {w.tag} lies below the ground plane z = 0")
        refs = [(self.feed_tag, self.feed_segment)]
        refs += [(ln.tag1, ln.seg1) for ln in self.lines] + [(ln.tag2, ln.seg2)
                                                            for ln in self.lines]
        for tag, seg in refs:
            if tag not in segs or not 1 <= seg <= segs[tag]:
                raise InputError(f"NecModel: segment {seg} of wire {tag} does not exist")

    def fingerprint(self) -> str:
        """SHA-256 (hex) of the structure: the cache key of its patterns."""
        return dataclass_fingerprint(self)


@dataclass(frozen=True)
class NecPattern:
    """Power gain on a regular (theta, phi) grid.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    theta_deg : ndarray, shape (n_theta,)
        Zenith angles in deg (uniform).
    phi_deg : ndarray, shape (n_phi,)
        Azimuths from east towards north in deg (uniform).
    gain : ndarray, shape (n_freq, n_theta, n_phi)
        Linear power gain relative to isotropic.
    impedance_ohm : ndarray of complex, shape (n_freq,)
        Input impedance at the feed.
    """

    freq_mhz: FloatArray
    theta_deg: FloatArray
    phi_deg: FloatArray
    gain: FloatArray
    impedance_ohm: np.ndarray


def _uniform(values: FloatArray, name: str) -> tuple[float, float, int]:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 1:
        raise InputError(f"{name} must be a 1-d array with at least one value")
    step = float(v[1] - v[0]) if v.size > 1 else 0.0
    if v.size > 1 and (step <= 0 or not np.allclose(np.diff(v), step, rtol=0, atol=1e-9)):
        raise InputError(f"{name} must be uniformly spaced and increasing")
    return float(v[0]), step, int(v.size)


def _check(code: int, what: str) -> None:
    if code != 0:
        import necpp

        raise InputError(f"NEC failed in {what}: {necpp.nec_error_message()}")


def _solve_one(model: NecModel, freq_mhz: float, theta: tuple[float, float, int],
               phi: tuple[float, float, int]) -> tuple[FloatArray, complex]:
    import necpp

    ctx = necpp.nec_create()
    try:
        for w in model.wires:
            _check(necpp.nec_wire(ctx, w.tag, w.n_segments, *w.start_m, *w.end_m, w.radius_m,
                                  1.0, 1.0), f"wire {w.tag}")
        _check(necpp.nec_geometry_complete(ctx, 1 if model.ground == "perfect" else 0),
               "geometry")
        if model.ground == "perfect":
            _check(necpp.nec_gn_card(ctx, 1, 0, 0, 0, 0, 0, 0, 0), "ground")
        else:
            _check(necpp.nec_gn_card(ctx, -1, 0, 0, 0, 0, 0, 0, 0), "ground")
        for ln in model.lines:
            z0 = -ln.z0_ohm if ln.crossed else ln.z0_ohm
            _check(necpp.nec_tl_card(ctx, ln.tag1, ln.seg1, ln.tag2, ln.seg2, z0, ln.length_m,
                                     ln.shunt1_s.real, ln.shunt1_s.imag, ln.shunt2_s.real,
                                     ln.shunt2_s.imag), "transmission line")
        _check(necpp.nec_fr_card(ctx, 0, 1, float(freq_mhz), 0.0), "frequency")
        _check(necpp.nec_ex_card(ctx, 0, model.feed_tag, model.feed_segment, 0, 1.0, 0, 0, 0, 0,
                                 0), "excitation")
        (t0, dt, nt), (p0, dp, nphi) = theta, phi
        _check(necpp.nec_rp_card(ctx, 0, nt, nphi, 0, 0, 0, 0, t0, p0, dt, dp, 0.0, 0.0),
               "radiation pattern")
        gain_db = np.array([[necpp.nec_gain(ctx, 0, i, j) for j in range(nphi)]
                            for i in range(nt)])
        z = complex(necpp.nec_impedance_real(ctx, 0), necpp.nec_impedance_imag(ctx, 0))
    finally:
        necpp.nec_delete(ctx)
    gain = np.where(gain_db <= _NO_GAIN_DB, 0.0, 10.0 ** (gain_db / 10.0))
    return gain, z


def _child(conn: Any, func: Callable[..., Any], args: tuple[Any, ...]) -> None:
    """The forked child of :func:`call_stoppable`: run, send the result (or the error)."""
    import signal

    from eorinfer.utils.interrupt import unblock_stop_signals

    for sig in (signal.SIGINT, signal.SIGTERM):  # killed quietly; the parent reports
        signal.signal(sig, signal.SIG_DFL)
    unblock_stop_signals()  # blocked across the fork
    try:
        out: Any = func(*args)
    except Exception as exc:  # noqa: BLE001 - raised again in the parent
        out = exc
    conn.send(out)
    conn.close()


def call_stoppable(func: Callable[..., Any], *args: Any) -> Any:
    """``func(*args)`` in a forked child while this process waits on a pipe.

    NEC solves are C calls of seconds that hold the GIL, during which Python cannot act on
    SIGINT / SIGTERM: run in a child, a signal raises here, the child is killed and reaped.
    Stop signals are blocked across the fork; without ``fork`` the call runs in this process.
    """
    import multiprocessing

    from eorinfer.utils.interrupt import stop_signals_blocked

    if "fork" not in multiprocessing.get_all_start_methods():
        return func(*args)
    mp = multiprocessing.get_context("fork")
    recv, send = mp.Pipe(duplex=False)
    proc = mp.Process(target=_child, args=(send, func, args), daemon=True)
    try:
        try:
            with stop_signals_blocked():
                proc.start()
        finally:
            send.close()
        got = recv.recv()
    except EOFError:
        proc.join()
        raise InputError(f"NEC stopped without a result (its process ended with exit code "
                         f"{proc.exitcode})") from None
    except BaseException:  # an interrupt: the solve is not finished, stop it now
        if proc.pid is not None:
            proc.kill()
            proc.join()
        raise
    finally:
        recv.close()
    proc.join()
    if isinstance(got, Exception):
        raise got
    return got


def _solve_stoppable(model: NecModel, freq_mhz: float, theta: tuple[float, float, int],
                     phi: tuple[float, float, int]) -> tuple[FloatArray, complex]:
    """:func:`_solve_one` through :func:`call_stoppable`, so that an interrupt stops it at once."""
    return call_stoppable(_solve_one, model, freq_mhz, theta, phi)


def compute_pattern(model: NecModel, freq_mhz: FloatArray, theta_deg: FloatArray,
                    phi_deg: FloatArray) -> NecPattern:
    """Run NEC at each frequency and read the power gain on a (theta, phi) grid.

    Parameters
    ----------
    model : NecModel
        The structure.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz (> 0).
    theta_deg : ndarray, shape (n_theta,)
        Uniform zenith angles in deg, within [0, 180] (within [0, 90] over a ground).
    phi_deg : ndarray, shape (n_phi,)
        Uniform azimuths in deg (from east towards north).

    Returns
    -------
    NecPattern
    """
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    if freq.ndim != 1 or np.any(~np.isfinite(freq)) or np.any(freq <= 0):
        raise ConfigError("freq_mhz", freq.tolist(), "finite frequencies > 0 MHz")
    theta, phi = _uniform(theta_deg, "theta_deg"), _uniform(phi_deg, "phi_deg")
    tmax = 90.0 if model.ground == "perfect" else 180.0
    th = np.asarray(theta_deg, float)
    if th.min() < 0 or th.max() > tmax + 1e-9:
        raise ConfigError("theta_deg", [float(th.min()), float(th.max())],
                          f"zenith angles within [0, {tmax:g}] deg")
    gains, imps = [], []
    for f in freq:
        g, z = _solve_stoppable(model, float(f), theta, phi)
        gains.append(g)
        imps.append(z)
    return NecPattern(freq_mhz=freq, theta_deg=np.asarray(theta_deg, float),
                      phi_deg=np.asarray(phi_deg, float), gain=np.array(gains),
                      impedance_ohm=np.array(imps))


def mirror_quadrant(pattern: NecPattern) -> NecPattern:
    """Extend a pattern computed for phi in [0, 90] deg to [0, 360] deg.

    Valid for structures symmetric under x -> -x and y -> -y (e.g. an LPDA with its boom on
    the z axis and its dipoles along x): G(phi) = G(180 - phi) = G(180 + phi) = G(360 - phi).

    Parameters
    ----------
    pattern : NecPattern
        With ``phi_deg`` running uniformly from 0 to 90 inclusive.

    Returns
    -------
    NecPattern
        With ``phi_deg`` from 0 to 360 inclusive.
    """
    phi = pattern.phi_deg
    if not (np.isclose(phi[0], 0.0) and np.isclose(phi[-1], 90.0)):
        raise InputError("mirror_quadrant needs phi_deg running from 0 to 90 deg")
    g = pattern.gain
    q2 = g[..., ::-1][..., 1:]          # phi in (90, 180]: G(180 - phi)
    half = np.concatenate([g, q2], axis=-1)  # [0, 180]
    full = np.concatenate([half, half[..., 1:]], axis=-1)  # (180, 360]: G(phi - 180)
    step = phi[1] - phi[0]
    new_phi = np.arange(full.shape[-1]) * step
    return NecPattern(freq_mhz=pattern.freq_mhz, theta_deg=pattern.theta_deg, phi_deg=new_phi,
                      gain=full, impedance_ohm=pattern.impedance_ohm)


def interpolate_pattern(pattern: NecPattern, n: FloatArray) -> FloatArray:
    """Bilinear interpolation of a full-azimuth pattern to unit directions.

    Parameters
    ----------
    pattern : NecPattern
        ``phi_deg`` must run uniformly from 0 to 360 inclusive; ``theta_deg`` uniformly from 0.
    n : ndarray, shape (n_dir, 3)
        Unit vectors (east, north, up).

    Returns
    -------
    ndarray, shape (n_freq, n_dir)
        Gain; zero outside the theta range of the grid and where n_z <= 0 over a ground.
    """
    n = np.asarray(n, dtype=float)
    if n.ndim != 2 or n.shape[1] != 3:
        raise InputError(f"n must have shape (n_dir, 3), got {n.shape}")
    th_grid, ph_grid = pattern.theta_deg, pattern.phi_deg
    if not (np.isclose(ph_grid[0], 0.0) and np.isclose(ph_grid[-1], 360.0)):
        raise InputError("interpolate_pattern needs phi_deg from 0 to 360 deg inclusive")
    theta = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
    phi = np.degrees(np.arctan2(n[:, 1], n[:, 0])) % 360.0
    dt = th_grid[1] - th_grid[0]
    dp = ph_grid[1] - ph_grid[0]
    ft = (theta - th_grid[0]) / dt
    fp = phi / dp
    inside = (ft >= 0) & (ft <= th_grid.size - 1 + 1e-9)
    i0 = np.clip(np.floor(ft).astype(int), 0, th_grid.size - 2)
    j0 = np.clip(np.floor(fp).astype(int), 0, ph_grid.size - 2)
    wt = np.clip(ft - i0, 0.0, 1.0)
    wp = np.clip(fp - j0, 0.0, 1.0)
    g = pattern.gain
    out = ((1 - wt) * (1 - wp) * g[:, i0, j0] + wt * (1 - wp) * g[:, i0 + 1, j0]
           + (1 - wt) * wp * g[:, i0, j0 + 1] + wt * wp * g[:, i0 + 1, j0 + 1])
    return np.where(inside[None, :], out, 0.0)


def halfwave_dipole_model(freq_mhz: float, radius_lambda: float = 1e-5,
                          n_segments: int = 51) -> NecModel:
    """A centre-fed half-wave dipole along x in free space (the NEC sanity check).

    Parameters
    ----------
    freq_mhz : float
        Frequency at which the dipole is half a wavelength long, MHz.
    radius_lambda : float
        Wire radius in wavelengths.
    n_segments : int
        Odd number of segments (the source sits on the middle one).

    Returns
    -------
    NecModel
    """
    if n_segments % 2 != 1:
        raise ConfigError("n_segments", n_segments, "an odd integer")
    lam = 299.792458 / freq_mhz
    half = lam / 4.0
    wire = NecWire(1, n_segments, (-half, 0.0, 0.0), (half, 0.0, 0.0), radius_lambda * lam)
    return NecModel(wires=(wire,), feed_tag=1, feed_segment=n_segments // 2 + 1)
