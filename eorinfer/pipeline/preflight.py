"""Checks a configuration must pass before any work starts.

These need more than one section (or a model's parameter list), so they run when a command
starts rather than when a section is built:

- :func:`estimate` counts, from the resolved configuration alone (no array of the size it
  checks is made, no map is read), the peak memory and a rough time of each step a command
  runs: the design, the simulation, the fit and the studies (SBC, model comparison,
  tolerance). :func:`check_memory` refuses a step whose estimate exceeds the memory available
  to this process (:func:`available_memory_bytes`), with one line that gives the estimate and
  the settings to lower, dominant first;
- :func:`check_design_file`: a ``design.file`` made for another array or other channels is an
  error naming the setting, the file's value and the configuration's;
- :func:`eorinfer.pipeline.checks.check_sampling` for the fit (walkers, channels, priors).

The sizes each estimate counts (float64 = 8 bytes, complex = 16 bytes) are F channels
(:func:`n_channels`), A antennas and K free weights (``array.*``), P objective pixels (the
upper hemisphere at ``design.nside``, 6 N_d^2, a quarter for a symmetric grid or line),
S sky pixels (12 ``sky.nside``^2), L LST instants (``observation.lst_bins`` x
``lst_samples_per_bin``) and D sampled parameters.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from eorinfer.errors import InputError
from eorinfer.pipeline.stage_names import MEASURED_STAGES
from eorinfer.utils.console import progress_log

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig

_GIB = float(1 << 30)
ASSUMED_FLOPS = 5e9  # rough sustained rate of one core on dense linear algebra, FLOP/s
BASE_BYTES = 250e6  # the interpreter, numpy, scipy, healpy and the package once imported
CALL_FLOPS = 1e6  # the Python cost of one likelihood call and its sampler step (~0.2 ms)
ITER_FLOPS = 2e7  # the Python cost of one optimiser iteration (about 4 ms), in FLOP
WARN_HOURS = 1.0  # a step estimated to take longer gets a warning


@dataclass(frozen=True)
class StepEstimate:
    """Memory and time of one step of a command.

    Attributes
    ----------
    step : str
        What runs ("design", "simulation", "fit", "SBC", ...).
    terms : tuple of (str, float, tuple of str)
        Each dominant array group: a description, its bytes and the settings it grows with.
    flops : float
        Floating-point operations (an upper-side count of the work).
    """

    step: str
    terms: tuple[tuple[str, float, tuple[str, ...]], ...]
    flops: float

    @property
    def bytes(self) -> float:
        """Estimated peak, bytes (the arrays of every term alive at once)."""
        return float(sum(t[1] for t in self.terms))

    @property
    def seconds(self) -> float:
        """Rough wall time on one core at :data:`ASSUMED_FLOPS`, s."""
        return self.flops / ASSUMED_FLOPS

    def knobs(self) -> list[str]:
        """The settings to lower, those of the largest term first."""
        out: list[str] = []
        for _, _, names in sorted(self.terms, key=lambda t: -t[1]):
            out += [n for n in names if n not in out]
        return out

    def dominant(self) -> str:
        """Description of the largest term."""
        return max(self.terms, key=lambda t: t[1])[0] if self.terms else ""


def available_memory_bytes() -> float:
    """Memory available to this process, bytes.

    The smallest of: ``MemAvailable`` of ``/proc/meminfo`` (Linux; else the free physical
    pages), the room left under a cgroup v2 ``memory.max`` and the address-space limit
    (``RLIMIT_AS``); ``$EORINFER_MAX_MEMORY_GB``, if set and not empty, is an optional lower
    cap (a budget on a shared machine). inf if nothing is known.
    """
    from eorinfer.errors import ConfigError

    limits = [_meminfo_available(), _cgroup_room(), _rlimit_as()]
    budget = os.environ.get("EORINFER_MAX_MEMORY_GB", "").strip()
    if budget:
        try:
            limits.append(float(budget) * _GIB)
        except ValueError:
            raise ConfigError("EORINFER_MAX_MEMORY_GB", budget, "a number of GiB") from None
    return min(limits)


def _meminfo_available() -> float:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def _cgroup_room() -> float:
    """The memory limit of this process's cgroup less what the cgroup uses, bytes.

    cgroup v2 (``memory.max``, ``memory.current``) or v1 (``memory.limit_in_bytes``,
    ``memory.usage_in_bytes``); the reclaimable page cache (``inactive_file`` of
    ``memory.stat``) does not count as used. inf without a limit.
    """
    try:
        with open("/proc/self/cgroup", encoding="ascii") as fh:
            lines = [ln.strip().split(":", 2) for ln in fh if ln.count(":") >= 2]
    except OSError:
        return float("inf")
    rooms = []
    for _, ctrl, rel in lines:
        if ctrl == "":
            names = ("memory.max", "memory.current", "inactive_file ")
            bases = (os.path.join("/sys/fs/cgroup", rel.lstrip("/")),)
        elif "memory" in ctrl.split(","):
            names = ("memory.limit_in_bytes", "memory.usage_in_bytes", "total_inactive_file ")
            bases = (os.path.join("/sys/fs/cgroup/memory", rel.lstrip("/")),
                     "/sys/fs/cgroup/memory")
        else:
            continue
        for base in bases:
            rooms.append(_room(base, *names))
    return min(rooms, default=float("inf"))


def _room(base: str, limit: str, usage: str, inactive: str) -> float:
    """``limit - (usage - inactive page cache)`` read from one cgroup folder, bytes."""
    try:
        with open(os.path.join(base, limit), encoding="ascii") as fh:
            top = fh.read().strip()
        if top == "max" or float(top) >= 2.0 ** 60:
            return float("inf")
        with open(os.path.join(base, usage), encoding="ascii") as fh:
            used = float(fh.read().strip())
        with open(os.path.join(base, "memory.stat"), encoding="ascii") as fh:
            used -= next((float(ln.split()[1]) for ln in fh if ln.startswith(inactive)), 0.0)
    except (OSError, ValueError, IndexError):
        return float("inf")
    return max(float(top) - used, 0.0)


def _rlimit_as() -> float:
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (ImportError, OSError, ValueError):
        return float("inf")
    return float("inf") if soft == resource.RLIM_INFINITY or soft < 0 else float(soft)


def n_channels(cfg: AnalysisConfig) -> int:
    """Number of channels of ``freqs`` (as :meth:`FreqsConfig.grid`, without building it)."""
    f = cfg.freqs
    return int(math.floor((f.stop_mhz - f.start_mhz) / f.step_mhz + 1e-9)) + 1


def _array_counts(cfg: AnalysisConfig) -> tuple[int, int, bool]:
    """(antennas A, free weights K, quadrant fold) of ``array``, without making a layout.

    A grid of size s has s^2 antennas (a line s); weights symmetric under the two mirrors
    leave ((s + 1) / 2)^2 - 1 free values for a grid ((s + 1) / 2 - 1 for a line), the
    reference weight being 1; other layouts have A - 1. A positions file counts its non-empty,
    non-comment lines.
    """
    a = cfg.array
    if a.layout in ("grid", "grid_free", "line"):
        s = int(a.size)
        if a.layout == "line":
            return s, (s + 1) // 2 - 1, True
        if a.layout == "grid":
            return s * s, ((s + 1) // 2) ** 2 - 1, True
        return s * s, s * s - 1, False
    if a.layout == "random_circle":
        return int(a.n_antennas), int(a.n_antennas) - 1, False
    n = _count_rows(a.positions_file)
    return n, max(n - 1, 1), False


def _count_rows(path: str | None) -> int:
    """Rows of a positions file (0 when it cannot be read: the layout reports that)."""
    if not path:
        return 0
    try:
        with open(path, "rb") as fh:
            return sum(1 for ln in fh if ln.strip() and not ln.lstrip().startswith(b"#"))
    except OSError:
        return 0


def design_estimate(cfg: AnalysisConfig) -> StepEstimate:
    """Memory and time of the design (``eorinfer.pipeline.assemble_design.run_design``).

    Peak bytes = 8 [F P (K' + 1)  (the cos response matrices of every channel, and the sin
    ones too (K' = 2K) unless the weights are symmetric (K' = K), design.setup)
    + 5 P A  (phases, cos, sin of the channel being built) + 3 (F + 1) H + 60 N_d^2
    (hemisphere, element power and 24 h sky on its H = 6 N_d^2 pixels) + (F + 21) S  (the
    sky cube at sky.nside, and making the map, see :func:`simulate_estimate`) + P K + 4 k^2
    (one Jacobian and its normal matrix or SVD, k = min(P, K)) + N_lst H (2F + 4s)  (the
    exact noise with ``design.noise_lst_bins`` = N_lst: the sky of every LST bin and its
    fringe tables, s = sqrt(A); 2 N_lst F A^2 for a non-grid layout)]
    and, with the sky-efficiency constraint (``design.min_sky_efficiency > 0``, fast
    optimiser), + 8 F (3 A^2 + A K) (the complex (F, A, A) covariance, and the real
    normalised copy and the expansion matrix of every channel). P = H, or H / 4 with the
    quadrant fold of a symmetric grid or line.
    Time: F x max_iterations x (P K k + k^3 + :data:`ITER_FLOPS`) flops of the optimiser,
    plus 40 F P A for the
    set-up and 10 F A^2 K for the constraint.
    """
    d = cfg.design
    f = n_channels(cfg)
    ant, free, fold = _array_counts(cfg)
    half = 6 * d.nside ** 2
    pix = half // (4 if fold else 1)
    sky = 12 * cfg.sky.nside ** 2
    small = min(pix, free)
    ant_knobs = {"file": ("array.positions_file",), "random_circle": ("array.n_antennas",)
                 }.get(cfg.array.layout, ("array.size",))
    ch = ("freqs.step_mhz",)
    n_lst = int(d.noise_lst_bins)
    grid = cfg.array.layout in ("grid", "grid_free", "line")
    terms = [
        (f"{f} channels x {pix} pixels x {free} free weights",
         8.0 * f * pix * ((1 if fold else 2) * free + 1), ("design.nside", *ant_knobs, *ch)),
        (f"{pix} pixels x {ant} antennas", 8.0 * 5 * pix * ant, ("design.nside", *ant_knobs)),
        (f"{f} channels x {half} hemisphere pixels",
         8.0 * (3 * (f + 1) * half + 60 * d.nside ** 2), ("design.nside", *ch)),
        (f"{f} channels x {sky} sky pixels", 8.0 * (f + 21) * sky, ("sky.nside", *ch)),
        (f"optimiser on {free} free weights", 8.0 * (pix * free + 4 * small * small),
         (*ant_knobs, "design.nside")),
        (f"exact noise over {n_lst} LST bins x {half} pixels", 8.0 * n_lst * half * (
            2 * f + 4 * math.sqrt(ant)), ("design.noise_lst_bins", "design.nside", *ch))
        if grid else (f"exact noise over {n_lst} LST bins x {f} channels x {ant} x {ant} "
                      "antennas", 16.0 * n_lst * f * ant * ant,
                      ("design.noise_lst_bins", *ant_knobs, *ch)),
    ]
    flops = (f * d.max_iterations * (pix * free * small + small ** 3 + ITER_FLOPS)
             + 40.0 * f * pix * ant)
    if d.min_sky_efficiency > 0 and d.optimizer == "fast":
        terms.append((f"{f} channels x {ant} x {ant} antenna covariance",
                      8.0 * f * (3.0 * ant * ant + ant * free), (*ant_knobs, *ch)))
        flops += 10.0 * f * ant * ant * max(free, 1)
    return StepEstimate("design", tuple(terms), float(flops))


def simulate_estimate(cfg: AnalysisConfig, n_antennas: int | None = None) -> StepEstimate:
    """Memory and time of the simulation (``eorinfer.pipeline.assemble_simulate.simulate``).

    Peak bytes = 8 [8 S  (making the sky map at sky.nside: the map, its rotation to the
    equatorial frame and the ring tables; traced 8.0 S at nside 512, whatever F, since the sky
    is scaled per channel in one place, ``SkyModel.temperature``; 21 S before)
    + 2 min(2^22, 16 F N^2)  (the beam on the drift rings, held in blocks of at most 2^22
    values, ``drift.average``) + 3 F x 4N  (ring means of the beam and of the sky per
    channel)] + 32 F L  (the spectra of every LST instant, their sums and
    weights); a beam file holds 8 F x 12 N_b^2 more (its own nside, N_b).
    Time: F S (10 + 8 A) (1 + L) flops with A the station's antennas (1 for an element beam).
    """
    f = n_channels(cfg)
    sky = 12 * cfg.sky.nside ** 2
    obs = cfg.observation
    lst = obs.lst_bins * obs.lst_samples_per_bin
    ch = ("freqs.step_mhz",)
    rings = min(float(1 << 22), 16.0 * f * cfg.sky.nside ** 2)
    terms = [(f"the sky map of {sky} pixels", 8.0 * 8 * sky, ("sky.nside",)),
             (f"{f} channels x {sky} sky pixels on the drift rings", 16.0 * rings,
              ("sky.nside", *ch)),
             (f"{f} channels x {4 * cfg.sky.nside} rings", 8.0 * 3 * f * 4 * cfg.sky.nside,
              (*ch, "sky.nside")),
             (f"{f} channels x {lst} LST instants", 32.0 * f * lst,
              ("observation.lst_bins", "observation.lst_samples_per_bin", *ch))]
    beam_nside = _beam_file_nside(cfg)
    if beam_nside:
        terms.append((f"{f} channels x {12 * beam_nside ** 2} beam pixels",
                      8.0 * f * 12 * beam_nside ** 2, ("beam.file", *ch)))
    ant = 1
    if cfg.beam.kind == "station":
        ant = n_antennas if n_antennas is not None else _array_counts(cfg)[0]
    flops = f * sky * (10.0 + 8.0 * ant) * (1.0 + lst)
    return StepEstimate("simulation", tuple(terms), float(flops))


def _beam_file_nside(cfg: AnalysisConfig) -> int:
    """NSIDE in the primary or first extension header of ``beam.file`` (0 if unknown)."""
    path = cfg.beam.file if cfg.beam.kind == "file" or cfg.beam.element == "file" else None
    if not path:
        return 0
    try:
        with open(path, "rb") as fh:
            head = fh.read(2880 * 4).decode("ascii", "replace")
    except OSError:
        return 0
    for k in range(0, len(head) - 80 + 1, 80):
        card = head[k:k + 80]
        if card.startswith("NSIDE "):
            try:
                return int(card[10:].split("/")[0].strip())
            except ValueError:
                return 0
    return 0


def _ndim(cfg: AnalysisConfig) -> int:
    from eorinfer.pipeline.checks import free_parameters

    return max(len(free_parameters(cfg)), 1)


def fit_estimate(cfg: AnalysisConfig, sampler: Any = None, step: str = "fit",
                 prefix: str = "sampler") -> StepEstimate:
    """Memory and time of one fit (``eorinfer.pipeline.fit``).

    ``sampler`` defaults to ``cfg.sampler``; a study passes its resolved sampler and the
    ``prefix`` its settings are spelt with.

    Peak bytes = 16 E W T (D + 1)  (emcee's chains of E ensembles x W walkers x T steps, and
    one copy for the convergence analysis) + 8 n_live x 120 (2D + 8 + R)  (dynesty's dead
    points, about 40 per live point, with R ``mcse_replicates`` weights each, and the copies
    its results hold: measured 106 MB for n_live = 1000, D = 4, R = 100) + 24 N_ref
    (D + 2) + 8 N_search D  (the referee's draws) + 8 F (64 + D). Time: likelihood calls x
    (50 F + 10 D^2 + :data:`CALL_FLOPS`) flops.
    """
    s = cfg.sampler if sampler is None else sampler
    d, f = _ndim(cfg), n_channels(cfg)
    terms: list[tuple[str, float, tuple[str, ...]]] = [
        (f"{f} channels", 8.0 * f * (64 + d), ("freqs.step_mhz",))]
    calls = 0.0
    if s.name in ("emcee", "both"):
        e = s.emcee
        n = float(e.ensembles) * e.walkers * e.steps
        terms.append((f"emcee chains of {e.ensembles} x {e.walkers} walkers x {e.steps} steps",
                      16.0 * n * (d + 1), (f"{prefix}.emcee.steps", f"{prefix}.emcee.walkers",
                                           f"{prefix}.emcee.ensembles")))
        calls += n
    if s.name in ("dynesty", "both"):
        y = s.dynesty
        terms.append((f"dynesty with {y.nlive} live points", 8.0 * y.nlive * 120 * (
            2 * d + 8 + y.advanced.mcse_replicates), (f"{prefix}.dynesty.nlive",
                                             f"{prefix}.dynesty.advanced.mcse_replicates")))
        calls += 40.0 * y.nlive * (1 + d) if y.maxcall is None else float(y.maxcall)
    if s.referee.run:
        r = s.referee
        terms.append((f"referee of {r.draws} draws", 24.0 * r.draws * (d + 2)
                      + 8.0 * r.advanced.n_search * d, (f"{prefix}.referee.draws",
                                               f"{prefix}.referee.advanced.n_search")))
        calls += r.draws + r.advanced.n_search
    return StepEstimate(step, tuple(terms), calls * (CALL_FLOPS + 50.0 * f + 10.0 * d * d))


def _scaled(est: StepEstimate, step: str, count: int, label: str, per_bytes: float,
            knob: str) -> StepEstimate:
    """``count`` fits of ``est`` one after the other (the study keeps ``per_bytes`` each)."""
    terms = (*est.terms, (f"{count} {label}", float(count) * per_bytes, (knob,)))
    return StepEstimate(step, terms, est.flops * count)


def _sbc_fit_estimate(cfg: AnalysisConfig, s: Any, names: tuple[str, ...]) -> StepEstimate:
    """One SBC draw's fits: one per sampler of ``sbc.samplers``, run one after another.

    The time is the sum over the samplers; the memory is the largest one's (each fit's arrays
    are gone before the next starts); SBC fits run no referee. A plug-in (ultranest,
    nautilus, an entry point) is estimated as a nested sampler with
    ``sbc.sampler.dynesty``'s live points, and its term says so.
    """
    import dataclasses

    fits: list[StepEstimate] = []
    for name in names or ("emcee", "dynesty"):
        as_name = name if name in ("emcee", "dynesty") else "dynesty"
        one_s = dataclasses.replace(s, name=as_name, referee=dataclasses.replace(
            s.referee, run=False))
        one = fit_estimate(cfg, one_s, "SBC", "sbc.sampler")
        if as_name != name:
            one = StepEstimate("SBC", tuple(
                (f"{name} (estimated as {label})" if label.startswith("dynesty") else label, b, k)
                for label, b, k in one.terms), one.flops)
        fits.append(one)
    largest = max(fits, key=lambda e: e.bytes)
    return StepEstimate("SBC", largest.terms, float(sum(e.flops for e in fits)))


def study_estimates(cfg: AnalysisConfig, command: str) -> list[StepEstimate]:
    """Memory and time of a study (``command``).

    ``sbc`` (sbc.n fits, each keeping n_post D draws and an F-channel
    spectrum), ``compare`` (one dynesty fit per model and seed, plus the prior-width reruns)
    and ``tolerance`` (n_draws fits per level and kind, each draw holding its (F, A) errors).
    """
    from eorinfer.config.inference import resolve_sampler

    d, f = _ndim(cfg), n_channels(cfg)
    if command == "sbc":
        s = resolve_sampler(cfg.sampler, cfg.sbc.sampler, "sbc.sampler")
        one = _sbc_fit_estimate(cfg, s, tuple(cfg.sbc.samplers))
        per_draw = 8.0 * (cfg.sbc.n_post * d + 4 * f + 4 * d) * max(len(cfg.sbc.samplers), 1)
        return [_scaled(one, "SBC", cfg.sbc.n, "prior draws", per_draw, "sbc.n")]
    if command == "compare":
        c = cfg.compare
        s = resolve_sampler(cfg.sampler, c.sampler, "compare.sampler")
        s = s.__class__(**{**{k: getattr(s, k) for k in s.__dataclass_fields__},
                           "name": "dynesty"})
        one = fit_estimate(cfg, s, "comparison", "compare.sampler")
        models = len(c.degrees) + len(c.signal_models) + 2 * len(c.foreground_models) + len(
            c.bands_mhz)
        runs = models * (len(c.seeds) + len(c.width_factors))
        return [_scaled(one, "comparison", max(runs, 1), "runs of the grid "
                        "(compare.degrees, signal_models, seeds, width_factors)", 8.0 * 64 * f,
                        "compare.seeds")]
    if command == "tolerance":
        t = cfg.tolerance
        levels = sum(len(getattr(t, {"phase": "phase_rms_rad", "cable": "cable_rms_m"}.get(
            k, f"{k}_rms"))) for k in t.kinds)
        ant = _array_counts(cfg)[0] if not cfg.design.file else 169
        one = fit_estimate(cfg, None, "tolerance")
        per_draw = 8.0 * f * (2 * ant + 8)
        return [_scaled(one, "tolerance", max(levels, 1) * t.n_draws,
                        "draws (tolerance.n_draws x levels)", per_draw, "tolerance.n_draws")]
    return []


def estimate(cfg: AnalysisConfig, steps: Iterable[str]) -> list[StepEstimate]:
    """The estimates of ``steps`` (among design, simulate, fit, sbc, compare, tolerance).

    Runs in milliseconds: only counts are used (a design.file or beam file is opened for its
    sizes, a positions file counted by lines).
    """
    out: list[StepEstimate] = []
    for step in steps:
        if step == "design":
            out.append(design_estimate(cfg))
        elif step == "simulate":
            out.append(simulate_estimate(cfg))
        elif step == "fit":
            out.append(fit_estimate(cfg))
        else:
            out += study_estimates(cfg, step)
    return out


def estimate_memory(cfg: AnalysisConfig, *, design: bool = True,
                    simulate: bool = True) -> dict[str, Any]:
    """Peak memory of the design and simulation steps, bytes.

    See :func:`design_estimate` and :func:`simulate_estimate` for the formulas.

    Returns
    -------
    dict
        ``design_bytes``, ``simulate_bytes``, ``peak_bytes`` (each with :data:`BASE_BYTES`
        added to the largest), ``design_flops``, ``n_freq``, ``n_antennas``, ``n_free``.
    """
    ant, free, _ = _array_counts(cfg)
    out: dict[str, Any] = {"n_freq": n_channels(cfg), "n_antennas": ant, "n_free": free,
                           "design_bytes": 0.0, "simulate_bytes": 0.0, "design_flops": 0.0}
    if design and not cfg.design.file:
        est = design_estimate(cfg)
        out.update(design_bytes=est.bytes, design_flops=est.flops)
    if simulate:
        out["simulate_bytes"] = simulate_estimate(cfg).bytes
    out["peak_bytes"] = max(out["design_bytes"], out["simulate_bytes"]) + BASE_BYTES
    return out


def _value(cfg: Any, key: str) -> Any:
    """The value of a dotted setting (a study's sampler key falls back to ``[sampler]``)."""
    obj: Any = cfg
    for part in key.split("."):
        obj = obj.get(part) if isinstance(obj, dict) else getattr(obj, part, None)
    head = key.split(".")[0]
    if obj is None and head in ("sbc", "compare") and ".sampler." in key:
        return _value(cfg, key.split(".", 1)[1])
    return obj


def _excess(cfg: AnalysisConfig, key: str) -> float:
    """How far a setting is above its default (below it for ``freqs.step_mhz``), >= 0."""
    from eorinfer.config import AnalysisConfig

    now, default = _value(cfg, key), _value(AnalysisConfig(), key)
    if not isinstance(now, int | float) or not isinstance(default, int | float) or (
            now <= 0 or default <= 0):
        return 0.0
    ratio = default / now if key == "freqs.step_mhz" else now / default
    return math.log(max(ratio, 1e-300))


def remedy(cfg: AnalysisConfig, est: StepEstimate) -> str:
    """The settings that shrink the largest term of ``est``, furthest from default first.

    Returns
    -------
    str
        e.g. ``"lower design.nside (now 2048) or array.size (now 3)"``, with ``raise
        freqs.step_mhz (now 1e-07: fewer channels)`` for the channel spacing.
    """
    top = max(est.terms, key=lambda t: t[1])[2] if est.terms else ()
    keys = sorted(top, key=lambda k: -_excess(cfg, k))
    parts = []
    for k in keys:
        v = _value(cfg, k)
        shown = f"{v:g}" if isinstance(v, float) else str(v)
        if k == "freqs.step_mhz":
            parts.append(f"raise {k} (now {shown}: fewer channels)")
        elif k == "array.positions_file":
            parts.append(f"lower the antennas of {k} (now {_count_rows(v)})")
        elif k == "beam.file":
            parts.append(f"lower the nside of {k} (now {_beam_file_nside(cfg)})")
        else:
            parts.append(f"lower {k} (now {shown})")
    return ", ".join(parts[:-1]) + (" or " if len(parts) > 1 else "") + (parts[-1]
                                                                         if parts else "")


def check_estimates(cfg: AnalysisConfig, estimates: Iterable[StepEstimate], *,
                    available: float | None = None,
                    log: Callable[[str], None] | None = None) -> None:
    """Refuse the first step whose peak exceeds the memory available; warn of a long one.

    Raises
    ------
    InputError
        ``the <step> would need about X GiB (<largest arrays>; about <time>) and Y GiB are
        available: lower <the settings of the largest arrays>`` (:func:`remedy`).
    """
    avail = available_memory_bytes() if available is None else float(available)
    for est in estimates:
        need = est.bytes + BASE_BYTES
        if need > avail:
            raise InputError(f"the {est.step} would need about {need / _GIB:.3g} GiB "
                             f"({est.dominant()}; about {_duration(est.seconds)}) and "
                             f"{avail / _GIB:.1f} GiB are available: {remedy(cfg, est)}")
        if est.seconds > WARN_HOURS * 3600.0:
            (log or progress_log())(
                f"warning: the {est.step} may take up to {_duration(est.seconds)} "
                f"({est.dominant()}, at {ASSUMED_FLOPS / 1e9:g} GFLOP/s); to be faster, "
                f"{remedy(cfg, est)}")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.0f} h"
    return f"{seconds / 86400:.2g} days"


def check_design_file(cfg: AnalysisConfig) -> None:
    """A ``design.file`` must be for the configured array and channels.

    The channels must be those of ``freqs``, or, when a measured spectrum is fitted
    (``data.file``), cover its band.

    Raises
    ------
    InputError
        A truncated or unreadable file, or one made for another array (layout, size,
        spacing, antenna positions) or other channels
        (:func:`eorinfer.pipeline.assemble_design.check_design_for`).
    """
    if not cfg.design.file:
        return
    from eorinfer.pipeline.assemble_design import check_design_for
    from eorinfer.products.design import read_design

    product = read_design(cfg.design.file)
    check_design_for(product, cfg, cfg.design.file, cover=bool(cfg.data.file))
    if cfg.array.layout in ("file", "random_circle"):  # positions not fixed by size, spacing
        import numpy as np

        from eorinfer.design.layouts import make_layout

        layout = make_layout(cfg.array)
        key = ("array.positions_file" if cfg.array.layout == "file"
               else "array.n_antennas / array.seed / array.diameter_m")
        if layout.n_antennas != product.n_antennas or not (
                np.allclose(layout.x_m, product.x_m, atol=1e-6)
                and np.allclose(layout.y_m, product.y_m, atol=1e-6)):
            raise InputError(f"design.file {cfg.design.file} was made for other antenna "
                             f"positions: its {product.n_antennas} antennas are not those of "
                             f"the configuration's {key} ({layout.n_antennas} antennas); "
                             "design again for this configuration")


def check_memory(cfg: AnalysisConfig, *, design: bool = True, simulate: bool = True,
                 available: float | None = None, steps: Iterable[str] = (),
                 log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every size pre-flight of a command, before any work.

    ``design`` and ``simulate`` say which of these the command runs (the design only without
    ``design.file``); ``steps`` adds the fit or a study ("fit", "sbc", "compare",
    "tolerance"). A given ``design.file`` is checked against the configuration first.

    Returns
    -------
    dict
        :func:`estimate_memory` of the design and the simulation.

    Raises
    ------
    InputError
        Naming the estimate, what is available and the settings that lower it.
    """
    check_design_file(cfg)
    names = (["design"] if design and not cfg.design.file else []) + (
        ["simulate"] if simulate else []) + list(steps)
    check_estimates(cfg, estimate(cfg, names), available=available, log=log)
    return estimate_memory(cfg, design=design, simulate=simulate)


def check_run(cfg: AnalysisConfig, *, log: Callable[[str], None] | None = None) -> list[str]:
    """Every pre-flight check of ``eorinfer run`` (memory of the stages it runs, sampling).

    Returns
    -------
    list of str
        Warnings (a prior that excludes the injected value), already logged.
    """
    from eorinfer.pipeline.checks import check_sampling

    stages = tuple(cfg.run.stages)
    if cfg.data.file:  # a measured spectrum: only these stages run (pipeline.run)
        stages = tuple(s for s in stages if s in MEASURED_STAGES)
    check_memory(cfg, design="design" in stages and cfg.beam.kind == "station",
                 simulate="simulate" in stages, steps=("fit",) if "fit" in stages else (),
                 log=log)
    if "fit" in stages:
        return check_sampling(cfg, log=log)
    return []
