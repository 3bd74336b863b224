"""Solving the channels of a design: one job per channel, or coupled in frequency.

``design.coupling`` (fast optimiser; IDFT and PSO solve each channel alone):

- ``independent``: each channel alone from its own least-squares start (parallel).
- ``warm_start``: channels in increasing (``design.sweep = "down"``: decreasing) frequency,
  each started from the previous solution, with the optional beam-change penalty
  ``design.smoothness`` (sequential).
- ``joint``: the warm-start solutions are projected on Legendre polynomials of frequency of
  degree ``design.joint_degree`` and refined jointly over all channels.

Every finished channel goes into the :class:`~eorinfer.design.checkpoint.DesignCheckpoint`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config.design import DesignConfig
from eorinfer.design.checkpoint import DesignCheckpoint, save_npy
from eorinfer.design.joint import solve_joint
from eorinfer.design.layouts import Layout
from eorinfer.design.objective import PixelSet
from eorinfer.design.optimise import (
    EtaPenalty,
    SensitivityConstraint,
    amplitude_lstsq,
    idft_guess,
    solve_channel,
    solve_sequence,
)
from eorinfer.design.parallel import imap_channels
from eorinfer.design.setup import DesignSetup, channel_problem
from eorinfer.utils.console import progress_bars, progress_meter
from eorinfer.utils.io import atomic_write_with
from eorinfer.utils.random import spawn


def _fast_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
              target: FloatArray, max_iter: int, eta_penalty: float,
              eta: EtaPenalty | None, sensitivity: SensitivityConstraint | None = None) -> tuple:
    prob = channel_problem(layout, freq, pixels, g2, g2z, target)
    sol = solve_channel(prob, amplitude_lstsq(prob), max_iterations=max_iter, eta=eta,
                        eta_penalty=eta_penalty, sensitivity=sensitivity)
    return sol.theta, sol.objective, sol.seconds, sol.nfev


def _pso_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
             target: FloatArray, options: dict[str, Any], rng: np.random.Generator) -> tuple:
    from eorinfer.design.pso import PSO

    prob = channel_problem(layout, freq, pixels, g2, g2z, target)
    pso = PSO(prob, n_particles=options["particles"], c1=options["c1"], c2=options["c2"],
              w=options["w"], spread=options["spread"])
    res = pso.run(idft_guess(prob), options["iterations"], rng=rng)
    return res.theta, res.objective, res.seconds, res.nfev


def _idft_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
              target: FloatArray) -> tuple:
    t0 = time.perf_counter()
    prob = channel_problem(layout, freq, pixels, g2, g2z, target)
    theta = idft_guess(prob)
    return theta, float(prob.objective(theta)), time.perf_counter() - t0, 1


def _jobs(setup: DesignSetup, dcfg: DesignConfig, todo: list[int], eta: EtaPenalty | None,
          sens: list[SensitivityConstraint | None]) -> tuple[Any, list[tuple]]:
    """The job function of ``design.optimizer`` and its argument tuples for channels ``todo``."""
    base = [setup.job_args(i) for i in todo]
    if dcfg.optimizer == "idft":
        return _idft_job, base
    if dcfg.optimizer == "pso":
        opts = {"particles": dcfg.pso_particles, "iterations": dcfg.pso_iterations,
                "c1": dcfg.pso_c1, "c2": dcfg.pso_c2, "w": dcfg.pso_w,
                "spread": dcfg.pso_spread}
        rngs = spawn(dcfg.seed, len(setup.freq_mhz))
        return _pso_job, [(*b, opts, rngs[i]) for b, i in zip(base, todo, strict=True)]
    return _fast_job, [(*b, dcfg.max_iterations, dcfg.eta_penalty, eta, sens[i])
                       for b, i in zip(base, todo, strict=True)]


def coupling_of(dcfg: DesignConfig) -> str:
    """The channel coupling in effect (``independent`` unless the fast optimiser)."""
    return dcfg.coupling if dcfg.optimizer == "fast" else "independent"


def solve_channels(setup: DesignSetup, dcfg: DesignConfig, ckpt: DesignCheckpoint, *,
                   eta: EtaPenalty | None, sens: list[SensitivityConstraint | None],
                   progress: bool = False) -> None:
    """Solve every channel not in ``ckpt`` yet (alone or warm-started); results go to ``ckpt``.

    Parameters
    ----------
    setup : DesignSetup
    dcfg : DesignConfig
    ckpt : DesignCheckpoint
    eta : EtaPenalty or None
        The eta_max penalty of the fast optimiser.
    sens : list of SensitivityConstraint or None, one per channel
    progress : bool
        Channels done on stderr: a tqdm bar on a terminal, one line per finished channel in
        a log.
    """
    freq = setup.freq_mhz
    bar = progress and progress_bars()
    with progress_meter("design", len(freq), enabled=bar, unit="channel") as meter:
        meter(sum(ckpt.done(i) for i in range(len(freq))))

        def report(i: int) -> None:
            text = f"{freq[i]:g} MHz  f = {ckpt.info[i, 0]:.3e} sr  ({ckpt.info[i, 1]:.2f} s)"
            if bar:
                meter(meter.n + 1, text)
            elif progress:
                print(f"design: {text}", file=sys.stderr, flush=True)

        _solve_all(setup, dcfg, ckpt, eta, sens, report)


def _solve_all(setup: DesignSetup, dcfg: DesignConfig, ckpt: DesignCheckpoint,
               eta: EtaPenalty | None, sens: list[SensitivityConstraint | None],
               report: Callable[[int], None]) -> None:
    """The loops of :func:`solve_channels`; ``report(i)`` after channel i is stored."""
    freq = setup.freq_mhz
    coupling = coupling_of(dcfg)
    if coupling == "independent":
        todo = [i for i in range(len(freq)) if not ckpt.done(i)]
        fn, jobs = _jobs(setup, dcfg, todo, eta, sens)
        for k, (theta, obj, secs, nfev) in imap_channels(fn, jobs, workers=dcfg.workers):
            ckpt.put(todo[k], theta, obj, secs, nfev)
            report(todo[k])
        return
    order = list(range(len(freq)))[::-1] if dcfg.sweep == "down" else list(range(len(freq)))
    start = [ckpt.theta[i] if ckpt.done(i) else None for i in order]
    seq = solve_sequence([setup.problems[i] for i in order], max_iterations=dcfg.max_iterations,
                         smoothness=dcfg.smoothness, eta=eta, eta_penalty=dcfg.eta_penalty,
                         start=start, sensitivity=[sens[i] for i in order],
                         weight_smoothness=dcfg.weight_smoothness)
    for i, sol in zip(order, seq, strict=True):
        if not ckpt.done(i):
            ckpt.put(i, sol.theta, sol.objective, sol.seconds, sol.nfev)
            report(i)


def refine_joint(setup: DesignSetup, dcfg: DesignConfig, ckpt: DesignCheckpoint,
                 sens: list[SensitivityConstraint | None]) -> tuple[FloatArray, dict[str, Any]]:
    """The joint refinement over all channels (``coupling = "joint"``), resumable.

    Returns
    -------
    thetas : ndarray, shape (n_chan, n_free)
    info : dict
        ``iterations``, ``cost``, ``degree`` (empty when read back from the checkpoint).
    """
    joint = ckpt.joint_path
    if ckpt.stage == "joint_done" and joint is not None and Path(joint).is_file():
        return np.load(joint), {}
    freq = setup.freq_mhz
    thetas, state = solve_joint(setup.problems, freq, ckpt.theta.copy(),
                                degree=dcfg.joint_degree, max_iterations=dcfg.max_iterations,
                                sensitivity=None if sens[0] is None else sens)
    info = {"iterations": state.iteration, "cost": state.cost,
            "degree": min(dcfg.joint_degree, len(freq) - 1)}
    if joint is not None:
        atomic_write_with(joint, lambda tmp: save_npy(tmp, thetas))
        ckpt.stage = "joint_done"
        ckpt.save()
    return thetas, info
