import numpy as np
import pytest

from eorinfer.beam.base import Beam
from eorinfer.design.joint import legendre_basis, solve_joint
from eorinfer.design.layouts import grid_layout, positions_layout
from eorinfer.design.objective import build_problem, fold_quadrant, full_pixels
from eorinfer.design.optimise import (
    LevenbergMarquardt,
    amplitude_lstsq,
    idft_guess,
    solve_channel,
    solve_sequence,
)
from eorinfer.design.pso import PSO
from eorinfer.design.targets import GaussianTarget
from eorinfer.geometry import C_LIGHT_M_S, hemisphere

ZEN = np.array([[0.0, 0.0, 1.0]])


class GroundDipole(Beam):
    label = "test dipole"

    def power(self, freq_mhz, n):
        lam = C_LIGHT_M_S / (np.asarray(freq_mhz)[:, None] * 1e6)
        nz = n[None, :, 2]
        p = (1 - n[None, :, 0] ** 2) * np.sin(2 * np.pi * 1.0 * nz / lam) ** 2
        return np.where(nz > 0, p, 0.0)


def _problems(layout, freqs, nside=8, target=None, fold=True):
    hemi = hemisphere(nside)
    px = (fold_quadrant(hemi.n, hemi.domega_sr)[0] if fold and layout.symmetric
          else full_pixels(hemi.n, hemi.domega_sr))
    el = GroundDipole()
    g2 = el.power(np.asarray(freqs, float), px.n)
    g2z = el.power(np.asarray(freqs, float), ZEN)[:, 0]
    tg = GaussianTarget(15.0)(px.n) if target is None else target
    return [build_problem(layout, f, px, g2[i], g2z[i], tg) for i, f in enumerate(freqs)], px


def test_lm_kernel_solves_rosenbrock():
    def fun(x):
        return np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]])

    def jac(x):
        return np.array([[-20 * x[0], 10.0], [-1.0, 0.0]])

    for method in ("normal", "svd"):
        lm = LevenbergMarquardt(fun, jac, rtol=1e-14, method=method)
        state = lm.run(np.array([-1.2, 1.0]), 500)
        np.testing.assert_allclose(state.theta, [1.0, 1.0], atol=1e-6)
        costs = [s.cost for s in lm.iterate(lm.init(np.array([-1.2, 1.0])), 50)]
        assert np.all(np.diff(costs) <= 0)  # every accepted step lowers the cost


def test_fast_recovers_reachable_target_weights(rng):
    """A target that some weights produce exactly: LM reaches f ~ 0 and those weights."""
    layout = grid_layout(5, 1.5)
    probs, px = _problems(layout, [70.0])
    true = np.array([0.8, 0.5, 0.6, 0.3, 0.45, 0.2, 0.3, 0.1])[: layout.n_free]
    reach = build_problem(layout, 70.0, px, probs[0].g2, probs[0].g2z, probs[0].beam(true))
    sol = solve_channel(reach, true + rng.normal(0, 0.05, layout.n_free))
    assert sol.objective < 1e-20
    np.testing.assert_allclose(sol.theta, true, atol=1e-6)


def test_fast_beats_idft_lstsq_and_pso_on_every_channel():
    layout = grid_layout(5, 1.5)
    probs, _ = _problems(layout, [50.0, 80.0, 110.0])
    for prob in probs:
        f_idft = prob.objective(idft_guess(prob))
        f_ls = prob.objective(amplitude_lstsq(prob))
        fast = solve_channel(prob)
        pso = PSO(prob, n_particles=20).run(idft_guess(prob), 60, rng=3)
        assert fast.objective <= min(f_ls, f_idft) + 1e-18
        assert fast.objective <= pso.objective * (1 + 1e-9)
        assert pso.objective <= f_idft  # the swarm keeps its start particle at the guess


def test_fast_handles_complex_array_factor(rng):
    layout = positions_layout(rng.uniform(-4, 4, 12), rng.uniform(-4, 4, 12))
    probs, _ = _problems(layout, [60.0])
    prob = probs[0]
    assert prob.smat is not None
    sol = solve_channel(prob)
    assert sol.objective < prob.objective(amplitude_lstsq(prob))


def test_pso_is_reproducible_and_leaves_global_rng_alone():
    layout = grid_layout(3, 1.5)
    prob = _problems(layout, [70.0])[0][0]
    before = np.random.get_state()[1].copy()  # noqa: NPY002 - checking it is untouched
    a = PSO(prob, n_particles=10).run(idft_guess(prob), 20, rng=11)
    b = PSO(prob, n_particles=10).run(idft_guess(prob), 20, rng=11)
    c = PSO(prob, n_particles=10).run(idft_guess(prob), 20, rng=12)
    after = np.random.get_state()[1]  # noqa: NPY002
    np.testing.assert_array_equal(before, after)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert not np.array_equal(a.theta, c.theta)
    assert np.all(np.diff(a.history) <= 0) and a.nfev == 10 * 21


def test_pso_run_equals_stepping_and_steps_leave_global_rng_alone():
    """run() swaps pyswarms' private stream in once per run, step() once per step: the same
    stream, so the same swarm; between steps the caller's global generator is its own."""
    layout = grid_layout(3, 1.5)
    prob = _problems(layout, [70.0])[0][0]
    guess = idft_guess(prob)
    ran = PSO(prob, n_particles=10).run(guess, 15, rng=5)
    pso = PSO(prob, n_particles=10)
    state = pso.init(guess, rng=5)
    history = []
    for _ in range(15):
        np.random.random(3)  # noqa: NPY002 - the caller uses the global generator meanwhile
        caller = np.random.get_state()  # noqa: NPY002
        state = pso.step(state)
        after = np.random.get_state()  # noqa: NPY002
        assert after[2] == caller[2]  # the caller's position in its stream, untouched
        np.testing.assert_array_equal(after[1], caller[1])
        history.append(state.best_cost)
    np.testing.assert_array_equal(state.best_pos, ran.theta)
    np.testing.assert_array_equal(history, ran.history)


def test_warm_sequence_and_smoothness_penalty():
    layout = grid_layout(5, 1.5)
    freqs = np.arange(60.0, 66.0)
    probs, _ = _problems(layout, freqs)
    free = [solve_channel(p).objective for p in probs]
    warm = list(solve_sequence(probs))
    # warm starts reach the same per-channel optimum here (within 1 %)
    np.testing.assert_allclose([s.objective for s in warm], free, rtol=1e-2)
    smooth = list(solve_sequence(probs, smoothness=100.0))
    jump = [np.sum((probs[i].beam(smooth[i].theta) - probs[i - 1].beam(smooth[i - 1].theta)) ** 2)
            for i in range(1, len(probs))]
    jump0 = [np.sum((probs[i].beam(warm[i].theta) - probs[i - 1].beam(warm[i - 1].theta)) ** 2)
             for i in range(1, len(probs))]
    assert np.sum(jump) <= np.sum(jump0) * (1 + 1e-6)
    resumed = list(solve_sequence(probs, start=[warm[0].theta, warm[1].theta] + [None] * 4))
    assert resumed[0].nfev == 0 and resumed[2].nfev > 0


def test_joint_fit_is_polynomial_in_frequency():
    layout = grid_layout(3, 1.5)
    freqs = np.linspace(60.0, 70.0, 6)
    probs, _ = _problems(layout, freqs)
    start = np.array([s.theta for s in solve_sequence(probs)])
    thetas, state = solve_joint(probs, freqs, start, degree=2, max_iterations=50)
    basis = legendre_basis(freqs, 3)
    coef, *_ = np.linalg.lstsq(basis, thetas, rcond=None)
    np.testing.assert_allclose(basis @ coef, thetas, atol=1e-10)
    proj = basis @ np.linalg.lstsq(basis, start, rcond=None)[0]
    cost_proj = sum(p.objective(t) for p, t in zip(probs, proj))
    assert state.cost <= cost_proj


def test_unconstrained_weights_never_worse_than_symmetric():
    sym = grid_layout(5, 1.5)
    free = grid_layout(5, 1.5, symmetric=False)
    ps = _problems(sym, [80.0])[0][0]
    pf = _problems(free, [80.0], fold=False)[0][0]
    s = solve_channel(ps)
    f = solve_channel(pf, free.reduce(sym.expand(s.theta)))
    assert pf.objective(free.reduce(sym.expand(s.theta))) == pytest.approx(s.objective,
                                                                            rel=1e-9)
    assert f.objective <= s.objective * (1 + 1e-9)
