"""Checks a configuration must pass before any work starts.

These need more than one section (or a model's parameter list), so they run when a command
starts rather than when a section is built:

- :func:`estimate_memory`: the peak memory of the design and of the simulation, from the
  number of pixels, channels and antennas; :func:`check_memory` refuses work that would not
  fit in the memory available, naming the estimate and the settings to lower;
- :func:`eorinfer.inference.checks.check_sampling` for the fit (walkers, channels, priors).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.console import progress_log

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig

_GIB = float(1 << 30)
ASSUMED_FLOPS = 5e9  # rough sustained rate of one core on dense linear algebra, FLOP/s


def available_memory_bytes() -> float:
    """Memory available to this process, bytes.

    ``$EORINFER_MAX_MEMORY_GB`` if set (a budget on a shared machine), else ``MemAvailable``
    of ``/proc/meminfo`` (Linux), else the free physical pages; inf if unknown.
    """
    budget = os.environ.get("EORINFER_MAX_MEMORY_GB")
    if budget:
        try:
            return float(budget) * _GIB
        except ValueError:
            raise ConfigError("EORINFER_MAX_MEMORY_GB", budget, "a number of GiB") from None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def estimate_memory(cfg: AnalysisConfig, *, design: bool = True,
                    simulate: bool = True) -> dict[str, Any]:
    """Peak memory of the design and simulation steps, bytes (an upper-side estimate).

    Design: every channel keeps its real response matrices (cos and sin parts, float64) of
    n_pix objective pixels x n_free free weights, and one channel at a time builds the phase,
    cos and sin matrices of n_pix x n_antennas, and the optimiser one Jacobian (n_pix x n_free)
    plus, when n_free > n_pix, normal matrices of n_free^2. n_pix is the upper hemisphere at
    ``design.nside`` (6 nside^2), a quarter of it for a symmetric grid or line.
    Simulation: a few float64 cubes of channels x 12 ``sky.nside``^2 (sky, beam, rotated sky).

    Parameters
    ----------
    cfg : AnalysisConfig
    design, simulate : bool
        Which steps to count.

    Returns
    -------
    dict
        ``design_bytes``, ``simulate_bytes``, ``peak_bytes``, ``design_flops`` (floating-point
        operations of the optimiser at its iteration cap: an upper bound of the work) and the
        counts used.
    """
    n_freq = int(cfg.freqs.grid().size)
    out: dict[str, Any] = {"n_freq": n_freq, "design_bytes": 0.0, "simulate_bytes": 0.0}
    if design and not cfg.design.file:
        from eorinfer.design.layouts import make_layout

        layout = make_layout(cfg.array)
        n_ant = int(np.size(layout.x_m))
        n_free = int(layout.n_free)
        folded = layout.kind in ("grid", "line") and bool(layout.symmetric)
        n_pix = 6 * cfg.design.nside ** 2 // (4 if folded else 1)
        out.update(n_antennas=n_ant, n_free=n_free, n_pix_design=n_pix)
        small = min(n_pix, n_free)
        out["design_bytes"] = 8.0 * (n_pix * (2.0 * n_freq * n_free + 3.0 * n_ant + n_free)
                                     + 3.0 * max(n_free - n_pix, 0) * n_free + small * small)
        # one SVD / eigensolve of the Jacobian per iteration and channel
        flops = n_freq * cfg.design.max_iterations * (n_pix * n_free * small + small ** 3)
        out["design_flops"] = float(flops)
    if simulate:
        n_sky = 12 * cfg.sky.nside ** 2
        out["n_pix_sky"] = n_sky
        out["simulate_bytes"] = 8.0 * 3.0 * n_freq * n_sky
    out["peak_bytes"] = max(out["design_bytes"], out["simulate_bytes"])
    return out


def check_memory(cfg: AnalysisConfig, *, design: bool = True, simulate: bool = True,
                 available: float | None = None) -> dict[str, Any]:
    """Refuse work whose estimated memory exceeds what is available.

    Parameters
    ----------
    cfg : AnalysisConfig
    design, simulate : bool
        Which steps the command runs.
    available : float, optional
        Bytes available (default :func:`available_memory_bytes`).

    Returns
    -------
    dict
        The estimate (:func:`estimate_memory`).

    Raises
    ------
    InputError
        Naming the estimate, what is available and the settings that lower it.
    """
    est = estimate_memory(cfg, design=design, simulate=simulate)
    avail = available_memory_bytes() if available is None else float(available)
    if est["design_bytes"] > avail:
        raise InputError(
            f"the design would need about {est['design_bytes'] / _GIB:.1f} GiB "
            f"({est['n_freq']} channels x {est['n_pix_design']} pixels x {est['n_free']} free "
            f"weights, {est['n_antennas']} antennas) and {avail / _GIB:.1f} GiB are available: "
            f"lower design.nside (now {cfg.design.nside}) or array.size (now {cfg.array.size}), "
            f"or use fewer channels (freqs.step_mhz, now {cfg.freqs.step_mhz:g})")
    hours = est.get("design_flops", 0.0) / ASSUMED_FLOPS / 3600.0
    if hours > 1.0:
        progress_log()(f"warning: the design may take up to {hours:.0f} h ({est['n_free']} "
                       f"free weights x {est['n_pix_design']} pixels x {est['n_freq']} "
                       f"channels, at {ASSUMED_FLOPS / 1e9:g} GFLOP/s); lower array.size or "
                       "design.nside to be faster")
    if est["simulate_bytes"] > avail:
        raise InputError(
            f"the simulation would need about {est['simulate_bytes'] / _GIB:.1f} GiB "
            f"({est['n_freq']} channels x {est['n_pix_sky']} sky pixels) and "
            f"{avail / _GIB:.1f} GiB are available: lower sky.nside (now {cfg.sky.nside}) or "
            f"use fewer channels (freqs.step_mhz, now {cfg.freqs.step_mhz:g})")
    return est


def check_run(cfg: AnalysisConfig, *, log: Callable[[str], None] | None = None) -> None:
    """Every pre-flight check of ``eorinfer run`` (memory of the stages it runs, sampling)."""
    from eorinfer.inference.checks import check_sampling

    stages = tuple(cfg.run.stages)
    if cfg.data.file:  # a measured spectrum: only these stages run (pipeline.run)
        from eorinfer.pipeline.run import MEASURED_STAGES

        stages = tuple(s for s in stages if s in MEASURED_STAGES)
    check_memory(cfg, design="design" in stages and cfg.beam.kind == "station",
                 simulate="simulate" in stages)
    if "fit" in stages:
        check_sampling(cfg, log=log)
