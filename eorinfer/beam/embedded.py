"""Embedded element patterns of the LPDA grid: each antenna seen with its neighbours in place.

The embedded pattern of an antenna is its far-field power gain when its own port is driven
(1 V) and every other antenna's port is terminated in the LNA input impedance ``load_ohm``
(default 100 ohm, or a per-channel complex table, :func:`read_load_table`; the impedance seen
at the antenna terminals, what the neighbours' currents flow into). The whole
13 x 13 structure is beyond a workstation (about 2,000 segments per 3 x 3, 25,000 for the
array), so the pattern of grid position (p, q) is computed from its k x k neighbourhood: the
antennas of the grid within k // 2 lattice steps in east and in north, at the array spacing.
An edge or corner antenna has fewer neighbours.

Position classes
----------------
Two positions whose neighbourhoods are the same set of lattice offsets share a pattern; the
LPDA (dipoles along east) is symmetric under x -> -x and y -> -y, so neighbourhoods that are
mirror images share it up to the mirror: P_(p,q)(n_x, n_y, n_z) = P_class(s_x n_x, s_y n_y, n_z)
with s = -1 along a mirrored axis. One NEC run per class and channel; on the 13 x 13 grid
k = 3 has 4 classes (interior, east/west edge, north/south edge, corner), k = 5 has 9.

A neighbourhood symmetric under both mirrors (e.g. an interior one) is computed on one
azimuth quadrant and mirrored (:func:`eorinfer.beam.nec.mirror_quadrant`); the others on the
full azimuth circle.

Caching
-------
One ``.npz`` per (class structure, load, k, spacing, element geometry, grid, channel) in the
NEC cache folder (:class:`eorinfer.beam.lpda.PatternCache`, files ``emb-*.npz``).
See ``docs/coupling.md`` for the cost per channel and the convergence in k.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.beam.coupling import NecArray, replicate, solve_array
from eorinfer.beam.lpda import LPDAGeometry, PatternCache, default_cache_dir
from eorinfer.beam.nec import NecPattern, interpolate_pattern, mirror_quadrant
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.mpi import get_mpi_comm

if TYPE_CHECKING:
    from eorinfer.beam.embedded_fields import FieldCache
    from eorinfer.config.design import ArrayConfig
    from eorinfer.config.simulate import BeamConfig

EMBEDDED_CACHE_FORMAT = 1
Offsets = tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class PositionClass:
    """A neighbourhood shape shared (up to a mirror) by grid positions.

    Attributes
    ----------
    offsets : tuple of (int, int)
        Lattice offsets (east, north) of the antennas present, (0, 0) the driven one; sorted.
    positions : tuple of (int, int, int, int)
        (p, q, s_x, s_y) of each grid position of the class: its neighbourhood mirrored by
        (s_x, s_y) is ``offsets``.
    """

    offsets: Offsets
    positions: tuple[tuple[int, int, int, int], ...]

    @property
    def symmetric(self) -> bool:
        """True when the neighbourhood is symmetric under both mirrors (quadrant grid)."""
        s = set(self.offsets)
        return all((-a, b) in s and (a, -b) in s for a, b in self.offsets)


def neighbourhood(p: int, q: int, size: int, k: int) -> Offsets:
    """Lattice offsets of the grid antennas within k // 2 steps of (p, q), sorted.

    Parameters
    ----------
    p, q : int
        Position index east and north, 0 .. size - 1.
    size : int
        Grid side s (s x s antennas).
    k : int
        Neighbourhood side (odd).

    Returns
    -------
    tuple of (int, int)
    """
    h = k // 2
    return tuple(sorted((a, b) for a in range(-h, h + 1) for b in range(-h, h + 1)
                        if 0 <= p + a < size and 0 <= q + b < size))


def canonical(offsets: Offsets) -> tuple[Offsets, int, int]:
    """The smallest of the four mirror images of a neighbourhood, and the mirror (s_x, s_y)."""
    images = []
    for sx in (1, -1):
        for sy in (1, -1):
            images.append((tuple(sorted((sx * a, sy * b) for a, b in offsets)), sx, sy))
    return min(images)


def position_classes(size: int, k: int) -> list[PositionClass]:
    """The classes of an s x s grid for neighbourhood side k (interior first).

    Parameters
    ----------
    size : int
        Grid side s.
    k : int
        Neighbourhood side (odd, >= 1).

    Returns
    -------
    list of PositionClass
        Ordered by decreasing number of antennas in the neighbourhood, then by offsets.
    """
    found: dict[Offsets, list[tuple[int, int, int, int]]] = {}
    for q in range(size):
        for p in range(size):
            offs, sx, sy = canonical(neighbourhood(p, q, size, k))
            found.setdefault(offs, []).append((p, q, sx, sy))
    keys = sorted(found, key=lambda o: (-len(o), o))
    return [PositionClass(o, tuple(found[o])) for o in keys]


def _check_params(k: int, load_ohm: complex, spacing_m: float, size: int) -> None:
    if not (isinstance(k, (int, np.integer)) and k >= 1 and k % 2 == 1):
        raise ConfigError("beam.embedded_k", k, "an odd integer >= 1")
    if not (np.isfinite(complex(load_ohm)) and complex(load_ohm).real > 0):
        raise ConfigError("beam.embedded_load_ohm", load_ohm, "a load with resistance > 0 ohm")
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise ConfigError("beam.embedded_spacing_m", spacing_m, "> 0 m")
    if not (isinstance(size, (int, np.integer)) and size >= 1 and size % 2 == 1):
        raise ConfigError("beam.embedded_grid_size", size, "an odd integer >= 1")


def check_embedded_array(beam_cfg: BeamConfig, array_cfg: ArrayConfig) -> None:
    """Refuse an embedded element whose neighbourhood grid is not the station's array.

    Called where ``beam.element = 'embedded'`` becomes the element of an array (the weight
    design, a station beam): the k x k neighbourhoods are cut from an
    ``embedded_grid_size`` square grid at ``embedded_spacing_m``, which must then be the
    array's own grid. With ``embedded_k = 1`` (the isolated LPDA) the grid is not used.

    Parameters
    ----------
    beam_cfg : BeamConfig
    array_cfg : ArrayConfig

    Raises
    ------
    ConfigError
        A layout that is not an s x s grid, or a grid size or spacing that differs.
    """
    if beam_cfg.embedded_k == 1:
        return
    if array_cfg.layout not in ("grid", "grid_free"):
        raise ConfigError("array.layout", array_cfg.layout,
                          "'grid' or 'grid_free' with beam.element = 'embedded' (its "
                          "neighbourhoods are cut from an s x s grid)")
    if beam_cfg.embedded_grid_size != array_cfg.size:
        raise ConfigError("beam.embedded_grid_size", beam_cfg.embedded_grid_size,
                          f"array.size = {array_cfg.size} (the embedded patterns' grid is "
                          "the array's)")
    if not np.isclose(beam_cfg.embedded_spacing_m, array_cfg.spacing_m, rtol=1e-12, atol=0.0):
        raise ConfigError("beam.embedded_spacing_m", beam_cfg.embedded_spacing_m,
                          f"array.spacing_m = {array_cfg.spacing_m:g} m (the embedded "
                          "patterns' grid is the array's)")


def _check_load_table(freq_mhz: FloatArray, z_ohm: np.ndarray
                      ) -> tuple[FloatArray, np.ndarray]:
    """Validated (frequencies MHz, complex impedances ohm) of a per-channel load table."""
    f = np.asarray(freq_mhz, dtype=float)
    z = np.asarray(z_ohm, dtype=complex)
    if f.ndim != 1 or f.shape != z.shape or f.size < 2:
        raise ConfigError("beam.embedded_load_file", f"{f.size} row(s)",
                          "a table of >= 2 rows 'freq_MHz R_ohm X_ohm'")
    if not (np.all(np.isfinite(f)) and np.all(np.diff(f) > 0) and f[0] > 0):
        raise ConfigError("beam.embedded_load_file", "its frequency column",
                          "strictly increasing frequencies > 0 MHz")
    if not (np.all(np.isfinite(z)) and np.all(z.real > 0)):
        bad = f[~(np.isfinite(z) & (z.real > 0))]
        raise ConfigError("beam.embedded_load_file", f"the load at {bad[0]:g} MHz",
                          "finite loads with resistance > 0 ohm")
    return f, z


def read_load_table(path: str | os.PathLike[str]) -> tuple[FloatArray, np.ndarray]:
    """Read a per-channel load table: whitespace columns ``freq_MHz R_ohm X_ohm``.

    The load is the impedance the antenna terminals see (the LNA input impedance referred to
    them); ``#`` starts a comment.

    Parameters
    ----------
    path : path

    Returns
    -------
    freq_mhz : ndarray, shape (n,)
    z_ohm : ndarray of complex, shape (n,)

    Raises
    ------
    InputError
        A missing or unreadable file.
    ConfigError
        A table that is not three numeric columns, or a bad row (:func:`_check_load_table`).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"beam.embedded_load_file {str(p)!r} does not exist")
    try:
        data = np.loadtxt(p, dtype=float, comments="#", ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"beam.embedded_load_file {str(p)!r} is not a numeric table: "
                         f"{str(exc).splitlines()[0]}") from None
    if data.shape[1] != 3:
        raise ConfigError("beam.embedded_load_file", f"{data.shape[1]} column(s)",
                          "three columns 'freq_MHz R_ohm X_ohm'")
    return _check_load_table(data[:, 0], data[:, 1] + 1j * data[:, 2])


class EmbeddedCache(PatternCache):
    """The NEC pattern cache, with keys of embedded patterns (files ``emb-<key>.npz``)."""

    def embedded_key(self, arr: NecArray, driven: int, load_ohm: complex, k: int,
                     spacing_m: float, element_hash: str, theta_deg: FloatArray,
                     phi_deg: FloatArray, freq_mhz: float) -> str:
        """SHA-256 of everything the pattern depends on (structure, load, k, grid, channel)."""
        text = "|".join(["embedded", arr.fingerprint(), str(driven), repr(complex(load_ohm)),
                         str(k), repr(float(spacing_m)), element_hash,
                         np.asarray(theta_deg, float).tobytes().hex(),
                         np.asarray(phi_deg, float).tobytes().hex(), repr(float(freq_mhz)),
                         str(EMBEDDED_CACHE_FORMAT)])
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def path(self, key: str) -> Path:
        """File of one cache entry."""
        return self.directory / f"emb-{key}.npz"


class EmbeddedElementBeam(Beam):
    """Embedded LPDA element patterns from k x k NEC neighbourhoods.

    Parameters
    ----------
    geometry : LPDAGeometry, optional
        The element (default: the paper's LPDA).
    k : int
        Neighbourhood side (odd; 1 = the isolated element, computed through the same path).
    load_ohm : complex
        Termination of the undriven ports (the LNA input impedance seen at the antenna
        terminals), ohm, at every channel.
    spacing_m : float
        Grid spacing d, m.
    grid_size : int
        Grid side s (odd); :meth:`power` is the pattern of the centre antenna.
    cache_dir : path, optional
        Pattern cache (default :func:`eorinfer.beam.lpda.default_cache_dir`).
    theta_step_deg, phi_step_deg : float
        NEC grid steps (each must divide 90 deg).
    load_table : (ndarray, ndarray), optional
        A load per channel in place of ``load_ohm``: frequencies in MHz, shape (n,), strictly
        increasing, and complex impedances in ohm, shape (n,), Re > 0; linearly interpolated
        (real and imaginary parts) at each channel, which must lie within the table
        (:func:`read_load_table`).
    """

    def __init__(self, geometry: LPDAGeometry | None = None, k: int = 3,
                 load_ohm: complex = 100.0, spacing_m: float = 1.5, grid_size: int = 13,
                 cache_dir: str | os.PathLike[str] | None = None, theta_step_deg: float = 1.0,
                 phi_step_deg: float = 2.0,
                 load_table: tuple[FloatArray, np.ndarray] | None = None) -> None:
        _check_params(k, load_ohm, spacing_m, grid_size)
        self.load_table = None if load_table is None else _check_load_table(*load_table)
        for name, step in (("beam.lpda_theta_step_deg", theta_step_deg),
                           ("beam.lpda_phi_step_deg", phi_step_deg)):
            if not (step > 0 and abs(90.0 / step - round(90.0 / step)) < 1e-9):
                raise ConfigError(name, step, "a step > 0 deg that divides 90 deg")
        self.geometry = geometry if geometry is not None else LPDAGeometry()
        if self.geometry.ground != "perfect":
            raise ConfigError("beam.lpda_ground", self.geometry.ground,
                              "'perfect' for embedded patterns (the array stands on a ground)")
        self.k, self.load_ohm, self.spacing_m = int(k), complex(load_ohm), float(spacing_m)
        self.grid_size = int(grid_size)
        self.cache = EmbeddedCache(cache_dir if cache_dir is not None else default_cache_dir())
        self.theta_step_deg, self.phi_step_deg = theta_step_deg, phi_step_deg
        self.classes = position_classes(self.grid_size, self.k)
        self._element = self.geometry.nec_model()
        self._memory: dict[tuple[Offsets, float], tuple[np.ndarray, complex]] = {}
        self._fields: dict[tuple[Offsets, float], tuple[np.ndarray, np.ndarray, complex]] = {}
        g = self.geometry
        self.label = (f"embedded LPDA (NEC): L0={g.longest_dipole_m:g} m, tau={g.tau:g}, "
                      f"sigma={g.sigma:g}, N={g.n_elements}, h={g.height_m:g} m, "
                      f"{g.segment_m:g} m segments; "
                      f"{self.k}x{self.k} neighbourhood at d={self.spacing_m:g} m, loads "
                      f"{self._load_text()}")

    def _load_text(self) -> str:
        if self.load_table is None:
            return f"{_fmt(self.load_ohm)} ohm"
        f, z = self.load_table
        return (f"from a table of {f.size} channels, {f[0]:g}-{f[-1]:g} MHz "
                f"({_fmt(complex(z[0]))} ... {_fmt(complex(z[-1]))} ohm)")

    def load_at(self, freq_mhz: float) -> complex:
        """The load impedance (ohm) of the undriven ports at one channel (MHz)."""
        if self.load_table is None:
            return self.load_ohm
        f, z = self.load_table
        if not f[0] - 1e-9 <= freq_mhz <= f[-1] + 1e-9:
            raise ConfigError("beam.embedded_load_file", f"a channel at {freq_mhz:g} MHz",
                              f"channels within the load table's {f[0]:g}-{f[-1]:g} MHz")
        return complex(np.interp(freq_mhz, f, z.real), np.interp(freq_mhz, f, z.imag))

    def __getstate__(self) -> dict[str, object]:
        """Pickled without the in-memory patterns (a pool job carries only the settings)."""
        state = self.__dict__.copy()
        state["_memory"] = {}
        state["_fields"] = {}
        return state

    @classmethod
    def from_config(cls, beam_cfg: BeamConfig) -> EmbeddedElementBeam:
        """The beam from the ``lpda_*``, ``embedded_*`` and ``cache_dir`` fields.

        The LPDA is segmented with ``embedded_segment_m`` (not ``lpda_segment_m``): 0.1 m
        changes the k = 3 pattern by an L1 of <= 0.006 against 0.05 m at a third of the cost
        (docs/coupling.md).
        """
        from dataclasses import replace

        geometry = LPDAGeometry.from_config(beam_cfg)
        seg = float(beam_cfg.embedded_segment_m)
        if not (np.isfinite(seg) and seg >= 2 * geometry.wire_radius_m):
            raise ConfigError("beam.embedded_segment_m", seg,
                              f">= 2 x wire radius = {2 * geometry.wire_radius_m:g} m "
                              "(thin-wire kernel)")
        table = (read_load_table(beam_cfg.embedded_load_file)
                 if beam_cfg.embedded_load_file else None)
        return cls(replace(geometry, segment_m=seg), k=beam_cfg.embedded_k,
                   load_ohm=beam_cfg.embedded_load_ohm, spacing_m=beam_cfg.embedded_spacing_m,
                   grid_size=beam_cfg.embedded_grid_size, cache_dir=beam_cfg.cache_dir,
                   theta_step_deg=beam_cfg.lpda_theta_step_deg,
                   phi_step_deg=beam_cfg.lpda_phi_step_deg, load_table=table)

    # -- structures -------------------------------------------------------------------------
    def structure(self, offsets: Offsets) -> tuple[NecArray, int]:
        """The NEC array of a neighbourhood and the index of its driven port."""
        pos = np.array(offsets, dtype=float) * self.spacing_m
        return replicate(self._element, pos), list(offsets).index((0, 0))

    def class_of(self, p: int, q: int) -> tuple[PositionClass, int, int]:
        """The class of grid position (p, q) and its mirror (s_x, s_y)."""
        if not (0 <= p < self.grid_size and 0 <= q < self.grid_size):
            raise InputError(f"grid position ({p}, {q}) is outside the {self.grid_size} x "
                             f"{self.grid_size} grid")
        offs, sx, sy = canonical(neighbourhood(p, q, self.grid_size, self.k))
        return next(c for c in self.classes if c.offsets == offs), sx, sy

    def _grid(self, symmetric: bool) -> tuple[FloatArray, FloatArray]:
        theta = np.linspace(0.0, 90.0, int(round(90.0 / self.theta_step_deg)) + 1)
        top = 90.0 if symmetric else 360.0
        phi = np.linspace(0.0, top, int(round(top / self.phi_step_deg)) + 1)
        return theta, phi

    def _key(self, cls: PositionClass, freq_mhz: float) -> str:
        arr, driven = self.structure(cls.offsets)
        theta, phi = self._grid(cls.symmetric)
        return self.cache.embedded_key(arr, driven, self.load_at(freq_mhz), self.k,
                                       self.spacing_m,
                                       self._element.fingerprint(), theta, phi, freq_mhz)

    # -- patterns ---------------------------------------------------------------------------
    def _channel(self, cls: PositionClass, freq_mhz: float) -> tuple[np.ndarray, complex]:
        mem = self._memory.get((cls.offsets, freq_mhz))
        if mem is not None:
            return mem
        arr, driven = self.structure(cls.offsets)
        theta, phi = self._grid(cls.symmetric)
        key = self._key(cls, freq_mhz)
        hit = self.cache.load(key)
        if hit is None:
            load = self.load_at(freq_mhz)
            loads = {i: load for i in range(arr.n_ports) if i != driven}
            gain, cur = solve_array(arr, freq_mhz, {driven: 1.0}, loads,
                                    (0.0, float(theta[1] - theta[0]), theta.size),
                                    (0.0, float(phi[1] - phi[0]), phi.size))
            assert gain is not None
            hit = (gain, complex(1.0 / cur[0]))
            self.cache.store(key, *hit)
        self._memory[(cls.offsets, freq_mhz)] = hit
        return hit

    def precompute(self, freq_mhz: FloatArray, *, workers: int = 1,
                   classes: Sequence[PositionClass] | None = None,
                   progress: Callable[[int, int], None] | None = None,
                   fields: bool = False) -> int:
        """Compute (and cache) every missing (class, channel) pattern, in parallel.

        The NEC runs are independent: under ``mpiexec`` (:mod:`eorinfer.utils.mpi`) rank r
        takes jobs r, r + size, ... and every rank receives all results; otherwise a
        process pool of ``workers`` processes (1 = in this process). Each result is written
        to the cache by the process that computed it (under MPI the ranks must share the
        cache folder only if later runs are to find the patterns).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Channels in MHz.
        workers : int
            Process-pool size without MPI (0 = all cores).
        classes : sequence of PositionClass, optional
            Default: every class of the grid.
        progress : callable, optional
            ``progress(done, total)`` after each job (in this process or on rank 0).
        fields : bool
            The complex fields (PyNEC, :meth:`class_field`) instead of the power patterns.

        Returns
        -------
        int
            Number of (class, channel) patterns that were missing (computed by this process,
            its pool or, under MPI, all ranks together).
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        known, run = ((self._known_field, self._field_channel) if fields
                      else (self._known, self._channel))
        store: dict = self._fields if fields else self._memory
        todo = [(c, float(f)) for c in (classes if classes is not None else self.classes)
                for f in freq if not known(c, float(f))]
        comm = get_mpi_comm()
        if comm is not None:
            rank, size = comm.Get_rank(), comm.Get_size()
            mine = {}
            for i in range(rank, len(todo), size):
                mine[i] = run(*todo[i])
                if progress is not None and rank == 0:
                    progress(len(mine) * size, len(todo))
            for part in comm.allgather(mine):
                for i, hit in part.items():
                    store[(todo[i][0].offsets, todo[i][1])] = hit
            return len(todo)
        nw = max(1, min((os.cpu_count() or 1) if workers <= 0 else workers, len(todo)))
        if nw == 1:
            for i, job in enumerate(todo):
                run(*job)
                if progress is not None:
                    progress(i + 1, len(todo))
            return len(todo)
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=nw) as pool:
            futures = {pool.submit(_pool_job, self, c, f, fields): (c, f) for c, f in todo}
            for done, fut in enumerate(as_completed(futures), start=1):
                c, f = futures[fut]
                store[(c.offsets, f)] = fut.result()
                if progress is not None:
                    progress(done, len(todo))
        return len(todo)

    def _known(self, cls: PositionClass, freq_mhz: float) -> bool:
        """True when the pattern is in memory or in the cache (and loads it)."""
        if (cls.offsets, freq_mhz) in self._memory:
            return True
        hit = self.cache.load(self._key(cls, freq_mhz))
        if hit is not None:
            self._memory[(cls.offsets, freq_mhz)] = hit
        return hit is not None

    def class_pattern(self, cls: PositionClass, freq_mhz: FloatArray) -> NecPattern:
        """Full-azimuth embedded pattern of a class (its canonical orientation).

        Parameters
        ----------
        cls : PositionClass
        freq_mhz : ndarray, shape (n_freq,)

        Returns
        -------
        NecPattern
            gain shape (n_freq, n_theta, n_phi), phi from 0 to 360 deg; ``impedance_ohm`` the
            embedded input impedance of the driven antenna (others loaded).
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        if np.any(~np.isfinite(freq)) or np.any(freq <= 0):
            raise ConfigError("freq_mhz", freq.tolist(), "finite frequencies > 0 MHz")
        got = [self._channel(cls, float(f)) for f in freq]
        theta, phi = self._grid(cls.symmetric)
        pat = NecPattern(freq_mhz=freq, theta_deg=theta, phi_deg=phi,
                         gain=np.array([g for g, _ in got]),
                         impedance_ohm=np.array([z for _, z in got]))
        return mirror_quadrant(pat) if cls.symmetric else pat

    def position_power(self, p: int, q: int, freq_mhz: FloatArray, n: FloatArray
                       ) -> FloatArray:
        """Embedded power gain of grid antenna (p, q), shape (n_freq, n_dir); 0 where n_z <= 0.

        Parameters
        ----------
        p, q : int
            Position index east and north (0 .. grid_size - 1; the centre is grid_size // 2).
        freq_mhz : ndarray, shape (n_freq,)
        n : ndarray, shape (n_dir, 3)
            Unit vectors (east, north, up).
        """
        n = np.asarray(n, dtype=float)
        if n.ndim != 2 or n.shape[1] != 3:
            raise InputError(f"n must have shape (n_dir, 3), got {n.shape}")
        cls, sx, sy = self.class_of(p, q)
        mirrored = n * np.array([sx, sy, 1.0])[None, :]
        out = interpolate_pattern(self.class_pattern(cls, freq_mhz), mirrored)
        return np.where(n[None, :, 2] > 0, out, 0.0)

    def mismatch_efficiency(self, p: int, q: int, freq_mhz: FloatArray) -> FloatArray:
        """1 - abs(Gamma)^2 between antenna (p, q) and its load, shape (n_freq,).

        From the embedded input impedance of the position's class (cached with its pattern)
        and :meth:`load_at`; the realised gain is :meth:`position_power` times this
        (:func:`eorinfer.beam.coupling.mismatch_efficiency`).
        """
        from eorinfer.beam.coupling import mismatch_efficiency

        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        cls, _, _ = self.class_of(p, q)
        z_in = self.class_pattern(cls, freq).impedance_ohm
        return mismatch_efficiency(z_in, np.array([self.load_at(float(f)) for f in freq]))

    def class_power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power of every class (canonical orientation), shape (n_class, n_freq, n_dir)."""
        out = []
        for cls in self.classes:
            p, q, sx, sy = cls.positions[0]
            out.append(self.position_power(p, q, freq_mhz,
                                           np.asarray(n, float) * np.array([sx, sy, 1.0])))
        return np.array(out)

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Embedded power gain of the centre antenna, shape (n_freq, n_dir)."""
        c = self.grid_size // 2
        return self.position_power(c, c, freq_mhz, n)

    # -- complex fields (PyNEC, eorinfer.beam.embedded_fields) ------------------------------
    per_antenna_fields = True
    """A station of these elements gives each antenna its own complex field."""

    def _field_channel(self, cls: PositionClass, freq_mhz: float
                       ) -> tuple[np.ndarray, np.ndarray, complex]:
        """(F_theta, F_phi) (n_theta, n_phi_full) and Z_in of a class at one channel, cached."""
        from eorinfer.beam.embedded_fields import array_fields

        mem = self._fields.get((cls.offsets, freq_mhz))
        if mem is not None:
            return mem
        arr, driven = self.structure(cls.offsets)
        theta, phi = self._grid(False)
        cache, key = self._field_key(cls, freq_mhz)
        hit = cache.load_field(key)
        if hit is None:
            fld = array_fields(arr, freq_mhz, self.load_at(freq_mhz), theta, phi,
                               driven=[driven])
            hit = (fld.e_theta[0], fld.e_phi[0], complex(fld.impedance_ohm[0]))
            cache.store_field(key, *hit)
        self._fields[(cls.offsets, freq_mhz)] = hit
        return hit

    def _field_key(self, cls: PositionClass, freq_mhz: float) -> tuple[FieldCache, str]:
        """The field cache and the key of a class's field at one channel."""
        from eorinfer.beam.embedded_fields import FieldCache

        arr, driven = self.structure(cls.offsets)
        theta, phi = self._grid(False)
        cache = FieldCache(self.cache.directory)
        return cache, cache.field_key(arr, driven, self.load_at(freq_mhz),
                                      self._element.fingerprint(), theta, phi, freq_mhz)

    def _known_field(self, cls: PositionClass, freq_mhz: float) -> bool:
        """True when the field is in memory or in the cache (and loads it)."""
        if (cls.offsets, freq_mhz) in self._fields:
            return True
        cache, key = self._field_key(cls, freq_mhz)
        hit = cache.load_field(key)
        if hit is not None:
            self._fields[(cls.offsets, freq_mhz)] = hit
        return hit is not None

    def class_field(self, cls: PositionClass, freq_mhz: FloatArray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Complex field (F_theta, F_phi) of a class, each shape (n_freq, n_theta, n_phi).

        On the full-azimuth grid (phi 0..360 deg), in sqrt(gain) and referred to the driven
        antenna's ground point (:mod:`eorinfer.beam.embedded_fields`); abs(F)^2 is the
        class's :meth:`class_pattern` gain to NEC precision.
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        got = [self._field_channel(cls, float(f)) for f in freq]
        return np.array([g[0] for g in got]), np.array([g[1] for g in got])

    def position_field(self, p: int, q: int, freq_mhz: FloatArray, n: FloatArray
                       ) -> np.ndarray:
        """Complex embedded field of grid antenna (p, q), shape (2, n_freq, n_dir).

        (F_theta, F_phi)(n) = (s_x F_theta,class(M n), s_y F_phi,class(M n)) with the
        position's mirror (s_x, s_y) (:func:`eorinfer.beam.embedded_fields.mirror_field`);
        zero where n_z <= 0.
        """
        from eorinfer.beam.embedded_fields import interpolate_field

        n = np.asarray(n, dtype=float)
        if n.ndim != 2 or n.shape[1] != 3:
            raise InputError(f"n must have shape (n_dir, 3), got {n.shape}")
        cls, sx, sy = self.class_of(p, q)
        e_t, e_p = self.class_field(cls, freq_mhz)
        theta, phi = self._grid(False)
        out = interpolate_field(theta, phi, e_t, e_p, n * np.array([sx, sy, 1.0])[None, :])
        return out * np.array([sx, sy], dtype=float)[:, None, None]

    def grid_indices(self, x_m: FloatArray, y_m: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        """Grid position (p, q) of each antenna at (x, y) m from the array centre.

        Raises
        ------
        InputError
            An antenna that is not on the grid_size x grid_size grid at spacing_m.
        """
        x, y = np.asarray(x_m, float).ravel(), np.asarray(y_m, float).ravel()
        c = self.grid_size // 2
        pf, qf = x / self.spacing_m + c, y / self.spacing_m + c
        p, q = np.round(pf).astype(int), np.round(qf).astype(int)
        off = (np.abs(pf - p) > 1e-6) | (np.abs(qf - q) > 1e-6) | (p < 0) | (q < 0) | (
            p >= self.grid_size) | (q >= self.grid_size)
        if np.any(off):
            i = int(np.argmax(off))
            raise InputError(f"antenna {i} at ({x[i]:g}, {y[i]:g}) m is not on the embedded "
                             f"patterns' {self.grid_size} x {self.grid_size} grid at "
                             f"{self.spacing_m:g} m")
        return p, q

    def antenna_groups(self, x_m: FloatArray, y_m: FloatArray
                       ) -> list[tuple[np.ndarray, int, int]]:
        """Antennas that share one field: (indices, p, q of one of them) per (class, mirror).

        Parameters
        ----------
        x_m, y_m : ndarray, shape (n_ant,)
            Antenna positions east and north of the array centre, m.

        Returns
        -------
        list of (ndarray of int, int, int)
            Indices into the antennas, in order of first appearance.
        """
        p, q = self.grid_indices(x_m, y_m)
        groups: dict[tuple[Offsets, int, int], list[int]] = {}
        for i, (pi, qi) in enumerate(zip(p, q, strict=True)):
            groups.setdefault(canonical(neighbourhood(int(pi), int(qi), self.grid_size,
                                                      self.k)), []).append(i)
        return [(np.array(ix), int(p[ix[0]]), int(q[ix[0]])) for ix in groups.values()]


def _pool_job(beam: EmbeddedElementBeam, cls: PositionClass, freq_mhz: float,
              fields: bool = False) -> tuple:
    """One (class, channel) NEC run in a pool worker (module level: picklable)."""
    return beam._field_channel(cls, freq_mhz) if fields else beam._channel(cls, freq_mhz)


def _fmt(z: complex) -> str:
    return f"{z.real:g}" if z.imag == 0 else f"{z.real:g}{z.imag:+g}j"
