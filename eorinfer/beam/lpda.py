"""The log-periodic dipole array (LPDA) element, modelled with NEC and cached on disk.

Geometry (default: the paper's modified 21CMA antenna, longest dipole 123.6 cm, axis to zenith)
-----------------------------------------------------------------------------------------------
Dipole k = 0 .. N-1 has length L_k = L_0 tau^k (L_0 the longest). The boom is vertical: the
longest dipole is at height h above the ground, and the gap between dipoles k and k+1 is
d_k = 2 sigma L_k (Carrel's spacing factor), so the shortest dipole is on top and the beam
points to the zenith. All dipoles lie along east-west (x).

Feed model
----------
The two-wire boom is modelled as NEC transmission lines (``TL`` cards, characteristic
impedance ``feeder_z0_ohm``, length = the dipole spacing) joining the centre segments of
neighbouring dipoles, each *crossed* (180 degree phase reversal), which is how the alternating
phasing of an LPDA is built. The 1 V source sits on the centre segment of the shortest dipole.
The end behind the longest dipole is left open or loaded with a shunt 1/Z0 (``termination``).
The boom does not radiate in this model (its two conductors carry opposite currents).

Caching
-------
Patterns are computed on a (theta, phi) grid (1 deg x 2 deg by default, phi over one quadrant
mirrored by symmetry) and stored one ``.npz`` per frequency under the cache directory, keyed by
the SHA-256 of the NEC structure, the grid and the frequency. The cache directory is, in order,
the ``cache_dir`` argument, else ``nec/`` in the user cache (:mod:`eorinfer.utils.cache`).
"""

from __future__ import annotations

import hashlib
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.beam.nec import (
    NecLine,
    NecModel,
    NecPattern,
    NecWire,
    compute_pattern,
    interpolate_pattern,
    mirror_quadrant,
)
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.cache import cache_root
from eorinfer.utils.io import atomic_write_bytes

if TYPE_CHECKING:
    from eorinfer.config.simulate import BeamConfig

CACHE_FORMAT = 1


@dataclass(frozen=True)
class LPDAGeometry:
    """Parameters of a vertical-boom log-periodic dipole array.

    Attributes
    ----------
    longest_dipole_m : float
        Length of the longest (lowest) dipole, m.
    tau : float
        Scale factor, 0 < tau < 1.
    sigma : float
        Spacing factor (d_k = 2 sigma L_k), > 0.
    n_elements : int
        Number of dipoles, >= 2.
    wire_radius_m : float
        Dipole wire radius, m.
    height_m : float
        Height of the longest dipole above the ground plane, m.
    ground : {'perfect', 'none'}
        Perfect ground plane at z = 0, or free space.
    feeder_z0_ohm : float
        Characteristic impedance of the crossed feed line, ohm.
    termination : {'open', 'matched'}
        Feed-line end at the longest dipole.
    segment_m : float
        Longest NEC segment, m (each dipole gets an odd number of segments, at least 5).
    """

    longest_dipole_m: float = 1.236
    tau: float = 0.88
    sigma: float = 0.07
    n_elements: int = 10
    wire_radius_m: float = 0.005
    height_m: float = 1.0
    ground: Literal["perfect", "none"] = "perfect"
    feeder_z0_ohm: float = 100.0
    termination: Literal["open", "matched"] = "open"
    segment_m: float = 0.05

    def __post_init__(self) -> None:
        checks = [
            (self.longest_dipole_m > 0, "lpda_longest_dipole_m", self.longest_dipole_m, "> 0 m"),
            (0 < self.tau < 1, "lpda_tau", self.tau, "a value in (0, 1)"),
            (self.sigma > 0, "lpda_sigma", self.sigma, "> 0"),
            (self.n_elements >= 2, "lpda_n_elements", self.n_elements, "an integer >= 2"),
            (self.wire_radius_m > 0, "lpda_wire_radius_m", self.wire_radius_m, "> 0 m"),
            (self.height_m >= 0, "lpda_height_m", self.height_m, ">= 0 m"),
            (self.ground in ("perfect", "none"), "lpda_ground", self.ground,
             "'perfect' or 'none'"),
            (self.feeder_z0_ohm > 0, "lpda_feeder_z0_ohm", self.feeder_z0_ohm, "> 0 ohm"),
            (self.termination in ("open", "matched"), "lpda_termination", self.termination,
             "'open' or 'matched'"),
            (self.segment_m > 0, "lpda_segment_m", self.segment_m, "> 0 m"),
        ]
        for ok, name, value, allowed in checks:
            if not ok:
                raise ConfigError(f"beam.{name}", value, allowed)
        if self.segment_m < 2 * self.wire_radius_m:
            raise ConfigError("beam.lpda_segment_m", self.segment_m,
                              f">= 2 x wire radius = {2 * self.wire_radius_m} m (thin-wire "
                              "kernel)")
        if self.ground == "perfect" and self.height_m <= self.wire_radius_m:
            raise ConfigError("beam.lpda_height_m", self.height_m,
                              "a height above the wire radius over a perfect ground")

    @property
    def lengths_m(self) -> FloatArray:
        """Dipole lengths, longest first, shape (n_elements,)."""
        return self.longest_dipole_m * self.tau ** np.arange(self.n_elements)

    @property
    def heights_m(self) -> FloatArray:
        """Dipole heights above the ground, longest (lowest) first, shape (n_elements,)."""
        gaps = 2.0 * self.sigma * self.lengths_m[:-1]
        return self.height_m + np.concatenate([[0.0], np.cumsum(gaps)])

    def nec_model(self) -> NecModel:
        """The NEC structure: dipoles along x, crossed feed lines, source on the top dipole."""
        wires = []
        for k, (length, z) in enumerate(zip(self.lengths_m, self.heights_m, strict=True)):
            nseg = max(5, int(np.ceil(length / self.segment_m)))
            nseg += 1 - nseg % 2  # odd: a centre segment for the feed port
            wires.append(NecWire(tag=k + 1, n_segments=nseg, start_m=(-length / 2, 0.0, z),
                                 end_m=(length / 2, 0.0, z), radius_m=self.wire_radius_m))
        centre = [w.n_segments // 2 + 1 for w in wires]
        lines = []
        for k in range(self.n_elements - 1):
            shunt1 = (1.0 / self.feeder_z0_ohm + 0j) if (self.termination == "matched"
                                                          and k == 0) else 0j
            lines.append(NecLine(tag1=k + 1, seg1=centre[k], tag2=k + 2, seg2=centre[k + 1],
                                 z0_ohm=self.feeder_z0_ohm, crossed=True,
                                 length_m=float(self.heights_m[k + 1] - self.heights_m[k]),
                                 shunt1_s=shunt1))
        top = self.n_elements
        return NecModel(wires=tuple(wires), feed_tag=top, feed_segment=centre[-1],
                        lines=tuple(lines), ground=self.ground)

    @classmethod
    def from_config(cls, beam_cfg: BeamConfig) -> LPDAGeometry:
        """Geometry from the ``lpda_*`` fields of a ``BeamConfig``."""
        return cls(longest_dipole_m=beam_cfg.lpda_longest_dipole_m, tau=beam_cfg.lpda_tau,
                   sigma=beam_cfg.lpda_sigma, n_elements=beam_cfg.lpda_n_elements,
                   wire_radius_m=getattr(beam_cfg, "lpda_wire_radius_m", 0.005),
                   height_m=beam_cfg.lpda_height_m,
                   ground=getattr(beam_cfg, "lpda_ground", "perfect"),
                   feeder_z0_ohm=getattr(beam_cfg, "lpda_feeder_z0_ohm", 100.0),
                   termination=getattr(beam_cfg, "lpda_termination", "open"),
                   segment_m=getattr(beam_cfg, "lpda_segment_m", 0.05))


def default_cache_dir() -> Path:
    """The ``nec`` folder of the user cache (:func:`eorinfer.utils.cache.cache_root`)."""
    return cache_root() / "nec"


class PatternCache:
    """One ``.npz`` per (structure, grid, frequency), written atomically.

    Parameters
    ----------
    directory : path
        Cache folder (created on first write).
    """

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self.directory = Path(directory)

    def key(self, model: NecModel, theta_deg: FloatArray, phi_deg: FloatArray,
            freq_mhz: float) -> str:
        """Cache key: SHA-256 of structure, grid, frequency and cache format."""
        text = "|".join([model.fingerprint(), np.asarray(theta_deg, float).tobytes().hex(),
                         np.asarray(phi_deg, float).tobytes().hex(), repr(float(freq_mhz)),
                         str(CACHE_FORMAT)])
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def path(self, key: str) -> Path:
        """File of one cache entry."""
        return self.directory / f"nec-{key}.npz"

    def load(self, key: str) -> tuple[FloatArray, complex] | None:
        """Gain grid and impedance of an entry, or None if absent or unreadable."""
        p = self.path(key)
        if not p.is_file():
            return None
        try:
            with np.load(p) as data:
                return data["gain"].astype(float), complex(data["impedance_ohm"])
        except (OSError, ValueError, KeyError):
            return None

    def store(self, key: str, gain: FloatArray, impedance: complex) -> None:
        """Write an entry atomically."""
        from eorinfer._version import __version__

        buf = io.BytesIO()
        np.savez(buf, gain=gain, impedance_ohm=np.complex128(impedance),
                 eorinfer_version=np.str_(__version__), format=np.int64(CACHE_FORMAT))
        atomic_write_bytes(self.path(key), buf.getvalue())


def lpda_pattern(geometry: LPDAGeometry, freq_mhz: FloatArray,
                 cache_dir: str | os.PathLike[str] | None = None, theta_step_deg: float = 1.0,
                 phi_step_deg: float = 2.0) -> NecPattern:
    """Full-azimuth NEC pattern of the LPDA at each frequency, from the cache where possible.

    Parameters
    ----------
    geometry : LPDAGeometry
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    cache_dir : path, optional
        Cache folder (default :func:`default_cache_dir`).
    theta_step_deg, phi_step_deg : float
        Grid steps; both must divide 90 deg.

    Returns
    -------
    NecPattern
        phi from 0 to 360 deg inclusive; theta from 0 to 90 (perfect ground) or 180 deg.
    """
    for name, step in (("theta_step_deg", theta_step_deg), ("phi_step_deg", phi_step_deg)):
        if not (step > 0 and abs(90.0 / step - round(90.0 / step)) < 1e-9):
            raise ConfigError(name, step, "a step > 0 deg that divides 90 deg")
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    model = geometry.nec_model()
    tmax = 90.0 if geometry.ground == "perfect" else 180.0
    theta = np.linspace(0.0, tmax, int(round(tmax / theta_step_deg)) + 1)
    phi = np.linspace(0.0, 90.0, int(round(90.0 / phi_step_deg)) + 1)
    cache = PatternCache(cache_dir if cache_dir is not None else default_cache_dir())
    gains, imps = [], []
    for f in freq:
        key = cache.key(model, theta, phi, float(f))
        hit = cache.load(key)
        if hit is None:
            pat = compute_pattern(model, [float(f)], theta, phi)
            hit = (pat.gain[0], complex(pat.impedance_ohm[0]))
            cache.store(key, *hit)
        gains.append(hit[0])
        imps.append(hit[1])
    quadrant = NecPattern(freq_mhz=freq, theta_deg=theta, phi_deg=phi, gain=np.array(gains),
                          impedance_ohm=np.array(imps))
    return mirror_quadrant(quadrant)


class LPDABeam(Beam):
    """Power pattern of the NEC-modelled LPDA element.

    Parameters
    ----------
    geometry : LPDAGeometry, optional
        Default: the paper's modified 21CMA antenna as read in DESIGN.md.
    cache_dir : path, optional
        NEC pattern cache (default :func:`default_cache_dir`).
    theta_step_deg, phi_step_deg : float
        Resolution of the NEC grid that is interpolated (bilinearly) to the directions.

    Notes
    -----
    The power is NEC's linear power gain (relative to isotropic, for a 1 V source), zero at and
    below the horizon. Patterns are computed lazily for the frequencies asked for and cached
    both on disk and in memory.
    """

    def __init__(self, geometry: LPDAGeometry | None = None,
                 cache_dir: str | os.PathLike[str] | None = None, theta_step_deg: float = 1.0,
                 phi_step_deg: float = 2.0) -> None:
        for name, step in (("beam.lpda_theta_step_deg", theta_step_deg),
                           ("beam.lpda_phi_step_deg", phi_step_deg)):
            if not (step > 0 and abs(90.0 / step - round(90.0 / step)) < 1e-9):
                raise ConfigError(name, step, "a step > 0 deg that divides 90 deg")
        self.geometry = geometry if geometry is not None else LPDAGeometry()
        self.cache_dir = cache_dir
        self.theta_step_deg = theta_step_deg
        self.phi_step_deg = phi_step_deg
        self._memory: dict[float, tuple[np.ndarray, complex]] = {}
        self._grid: tuple[FloatArray, FloatArray] | None = None
        g = self.geometry
        self.label = (f"LPDA (NEC): L0={g.longest_dipole_m:g} m, tau={g.tau:g}, "
                      f"sigma={g.sigma:g}, N={g.n_elements}, h={g.height_m:g} m, "
                      f"ground={g.ground}")

    @classmethod
    def from_config(cls, beam_cfg: BeamConfig) -> LPDABeam:
        """Build the beam from the ``lpda_*`` and ``cache_dir`` fields of a ``BeamConfig``.

        Raises
        ------
        ConfigError
            On invalid geometry or a grid step that does not divide 90 deg.
        """
        return cls(LPDAGeometry.from_config(beam_cfg), cache_dir=beam_cfg.cache_dir,
                   theta_step_deg=getattr(beam_cfg, "lpda_theta_step_deg", 1.0),
                   phi_step_deg=getattr(beam_cfg, "lpda_phi_step_deg", 2.0))

    def pattern(self, freq_mhz: FloatArray) -> NecPattern:
        """The full-azimuth NEC grid pattern at ``freq_mhz``, shape (n_freq, n_theta, n_phi)."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        missing = [float(f) for f in freq if float(f) not in self._memory]
        if missing:
            pat = lpda_pattern(self.geometry, np.array(missing), self.cache_dir,
                               self.theta_step_deg, self.phi_step_deg)
            for f, g, z in zip(missing, pat.gain, pat.impedance_ohm, strict=True):
                self._memory[f] = (g, complex(z))
            self._grid = (pat.theta_deg, pat.phi_deg)
        assert self._grid is not None
        theta, phi = self._grid
        entries = [self._memory[float(f)] for f in freq]
        return NecPattern(freq_mhz=freq, theta_deg=theta, phi_deg=phi,
                          gain=np.array([e[0] for e in entries]),
                          impedance_ohm=np.array([e[1] for e in entries]))

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power gain, shape (n_freq, n_dir); zero where n_z <= 0."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        n = np.asarray(n, dtype=float)
        if n.ndim != 2 or n.shape[1] != 3:
            raise InputError(f"n must have shape (n_dir, 3), got {n.shape}")
        if np.any(~np.isfinite(freq)) or np.any(freq <= 0):
            raise ConfigError("freq_mhz", freq.tolist(), "finite frequencies > 0 MHz")
        out = interpolate_pattern(self.pattern(freq), n)
        return np.where(n[None, :, 2] > 0, out, 0.0)
