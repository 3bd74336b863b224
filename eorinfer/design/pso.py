"""Particle swarm optimisation of Eq. fobj through ``pyswarms`` (the paper's method).

This is the only module that imports pyswarms. The swarm is the pyswarms global-best PSO
(star topology), driven here step by step from its backend (``create_swarm``,
``compute_pbest``, ``Star.compute_gbest/compute_velocity/compute_position``) so that the loop
has the kernel/driver split of STYLE.md item 4: :meth:`PSO.init` and :meth:`PSO.step` are the
kernel, :meth:`PSO.iterate` yields each state and :meth:`PSO.run` exhausts it.

Reproducibility
---------------
pyswarms draws its random numbers from numpy's *global* legacy generator. The package never
seeds that generator globally. Instead

- the initial positions are drawn from our own :class:`numpy.random.Generator` (a Gaussian
  cloud around the IDFT guess) and passed as ``init_pos``, and
- pyswarms' own draws (the velocity update) come from a private legacy stream,
  :class:`_LegacyStream`, seeded once per swarm from our Generator: while pyswarms moves the
  swarm, the stream's state is swapped into the global generator and the caller's state is
  swapped back afterwards. :meth:`PSO.step` swaps once per step; :meth:`PSO.run`, which runs
  no caller code between steps, swaps once per run (the same stream, so the same numbers as
  stepping through :meth:`PSO.iterate`). Swapping costs about four state copies; re-seeding a
  ``RandomState`` every step, as this driver did before, cost more than pyswarms' own
  arithmetic (the driver took 1.6-1.8x the time of plain ``GlobalBestPSO.optimize``).

A run is therefore a deterministic function of the seed, and code outside this module sees
the global generator untouched. (Threads that use the global generator concurrently would
still interleave with it: run PSO channels in processes, as :mod:`eorinfer.design.parallel`
does.)
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.design.objective import ChannelProblem
from eorinfer.utils.random import SeedLike, as_rng

_QUIET_LOGGING = os.path.join(os.path.dirname(__file__), "pyswarms_logging.yml")


@contextlib.contextmanager
def _quiet_pyswarms() -> Iterator[None]:
    """Stop pyswarms from reconfiguring logging while it builds its objects.

    Every pyswarms ``Reporter`` (created at import and by topologies) installs an INFO-level
    root handler on stderr and a ``report.log`` file in the working directory, unless the
    ``LOG_CFG`` environment variable names a logging configuration. Point it, for the
    duration, at a configuration that changes nothing.
    """
    saved = os.environ.get("LOG_CFG")
    os.environ["LOG_CFG"] = _QUIET_LOGGING
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("LOG_CFG", None)
        else:
            os.environ["LOG_CFG"] = saved


class _LegacyStream:
    """A private stream for pyswarms' draws from numpy's global legacy generator.

    Parameters
    ----------
    rng : numpy.random.Generator
        Seeds the stream (one draw).
    """

    def __init__(self, rng: np.random.Generator) -> None:
        seed = int(rng.integers(0, 2**32 - 1))
        self._state = np.random.RandomState(seed).get_state()  # noqa: NPY002 - private

    @contextlib.contextmanager
    def active(self) -> Iterator[None]:
        """Make the stream the global legacy state; keep its progress and restore the caller's."""
        saved = np.random.get_state()  # noqa: NPY002 - save, never seed, the global state
        np.random.set_state(self._state)  # noqa: NPY002 - local, restored below
        try:
            yield
        finally:
            self._state = np.random.get_state()  # noqa: NPY002
            np.random.set_state(saved)  # noqa: NPY002 - restore the caller state


@dataclass
class PSOState:
    """Mutable swarm state of one channel (a pyswarms ``Swarm`` plus bookkeeping).

    Attributes
    ----------
    swarm : pyswarms.backend.swarms.Swarm
    iteration : int
    nfev : int
        Objective evaluations (particles times iterations).
    """

    swarm: object
    iteration: int
    nfev: int

    @property
    def best_cost(self) -> float:
        """Best objective found so far, sr."""
        return float(self.swarm.best_cost)

    @property
    def best_pos(self) -> FloatArray:
        """Best parameters found so far, shape (n_free,)."""
        return np.asarray(self.swarm.best_pos, float)


@dataclass(frozen=True)
class PSOResult:
    """Outcome of :meth:`PSO.run`.

    Attributes
    ----------
    theta : ndarray, shape (n_free,)
    objective : float
        Eq. fobj at ``theta``, sr.
    history : ndarray, shape (n_iter,)
        Best cost after each iteration.
    nfev : int
    seconds : float
    """

    theta: FloatArray
    objective: float
    history: FloatArray
    nfev: int
    seconds: float


class PSO:
    """Global-best PSO on one channel's objective.

    Parameters
    ----------
    problem : ChannelProblem
    n_particles : int
        Swarm size.
    c1, c2, w : float
        Cognitive, social and inertia coefficients (pyswarms ``options``).
    spread : float
        Standard deviation of the initial cloud around the guess, relative to the rms of the
        guess.
    """

    def __init__(self, problem: ChannelProblem, *, n_particles: int = 40, c1: float = 0.5,
                 c2: float = 0.3, w: float = 0.9, spread: float = 0.1) -> None:
        with _quiet_pyswarms():
            import pyswarms.backend as psb
            from pyswarms.backend.topology import Star

            self.topology = Star()
        self._psb = psb
        self.problem = problem
        self.n_particles = int(n_particles)
        self.options = {"c1": float(c1), "c2": float(c2), "w": float(w)}
        self.spread = float(spread)

    def init(self, guess: FloatArray, rng: SeedLike = None) -> PSOState:
        """Create the swarm around ``guess`` (particle 0 sits exactly on it)."""
        gen = as_rng(rng)
        guess = np.asarray(guess, float)
        scale = self.spread * max(float(np.sqrt(np.mean(guess**2))), 1e-3)
        pos = guess + scale * gen.standard_normal((self.n_particles, guess.size))
        pos[0] = guess
        self._stream = _LegacyStream(gen)
        with self._stream.active():
            swarm = self._psb.create_swarm(n_particles=self.n_particles, dimensions=guess.size,
                                     options=self.options, init_pos=pos)
        swarm.current_cost = self.problem.objective(swarm.position)
        swarm.pbest_pos, swarm.pbest_cost = swarm.position.copy(), swarm.current_cost.copy()
        swarm.best_pos, swarm.best_cost = self.topology.compute_gbest(swarm)
        return PSOState(swarm, 0, self.n_particles)

    def step(self, state: PSOState) -> PSOState:
        """Move the particles once, evaluate, update personal and global bests."""
        with self._stream.active():
            return self._step(state)

    def _step(self, state: PSOState) -> PSOState:
        """:meth:`step` inside an active stream (pyswarms draws from the global generator)."""
        swarm = state.swarm
        swarm.velocity = self.topology.compute_velocity(swarm)
        swarm.position = self.topology.compute_position(swarm)
        swarm.current_cost = self.problem.objective(swarm.position)
        swarm.pbest_pos, swarm.pbest_cost = self._psb.compute_pbest(swarm)
        best_pos, best_cost = self.topology.compute_gbest(swarm)
        if best_cost < swarm.best_cost:
            swarm.best_pos, swarm.best_cost = best_pos, best_cost
        return PSOState(swarm, state.iteration + 1, state.nfev + self.n_particles)

    def iterate(self, state: PSOState, iterations: int) -> Iterator[PSOState]:
        """Yield the state after each of ``iterations`` steps."""
        for _ in range(iterations):
            state = self.step(state)
            yield state

    def run(self, guess: FloatArray, iterations: int = 200, rng: SeedLike = None) -> PSOResult:
        """Run ``iterations`` steps from ``guess`` and return the best point.

        The same states as :meth:`iterate`, with the legacy stream swapped in once for the
        whole loop rather than once per step.
        """
        t0 = time.perf_counter()
        state = self.init(guess, rng)
        history = []
        with self._stream.active():  # no caller code runs until the loop ends: one swap
            for _ in range(iterations):
                state = self._step(state)
                history.append(state.best_cost)
        theta = state.best_pos
        return PSOResult(theta=theta, objective=float(self.problem.objective(theta)),
                         history=np.asarray(history), nfev=state.nfev,
                         seconds=time.perf_counter() - t0)
