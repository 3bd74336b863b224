"""The emcee adapter's moves keep their target; ensembles in one sampler never mix."""

import emcee
import numpy as np
import pytest

from eorinfer.samplers.moves import DifferentialEvolution, Snooker, Stretch


def _normal(x):
    return -0.5 * np.sum(x * x, axis=1)


@pytest.mark.parametrize("move", [Stretch, DifferentialEvolution,
                                  pytest.param(Snooker, marks=pytest.mark.slow)])
def test_each_move_samples_a_standard_normal(move):
    """6-d N(0, 1), one move alone: every variance 1 (emcee 3.1.6's snooker gives ~0.67)."""
    ndim, nwalk = 6, 32
    s = emcee.EnsembleSampler(nwalk, ndim, _normal, vectorize=True, moves=[move(1)])
    s.random_state = np.random.RandomState(5).get_state()  # noqa: NPY002 - emcee's RNG
    s.run_mcmc(np.random.default_rng(5).standard_normal((nwalk, ndim)), 4000)
    draws = s.get_chain(discard=500).reshape(-1, ndim)
    tau = float(np.max(emcee.autocorr.integrated_time(s.get_chain(discard=500), quiet=True)))
    ess = draws.shape[0] / tau
    var = np.var(draws, axis=0)
    # the variance of a normal sample has sd sqrt(2 / ESS): 6 sd of room, per dimension
    assert np.all(np.abs(var - 1.0) < 6 * np.sqrt(2.0 / ess)), (var, ess)
    assert np.all(np.abs(np.mean(draws, axis=0)) < 6 / np.sqrt(ess))


@pytest.mark.parametrize("move", ["stretch", "de", "snooker"])
def test_ensembles_in_one_sampler_never_use_each_others_walkers(move):
    """Ensemble 0 about 0, ensemble 1 about 1000: every proposal stays by its own ensemble.

    A proposal built from a walker of the other ensemble would land hundreds of units away.
    """
    ndim, nwalk, n_ens = 3, 16, 2
    block_move = {"stretch": Stretch, "de": DifferentialEvolution, "snooker": Snooker}[move]
    seen = []

    def two_modes(x):  # N(0, 1) about 0 or about 1000 (whichever is nearer)
        seen.append(x.copy())
        c = np.where(x[:, :1] > 500.0, 1000.0, 0.0)
        return -0.5 * np.sum((x - c) ** 2, axis=1)

    s = emcee.EnsembleSampler(n_ens * nwalk, ndim, two_modes, vectorize=True,
                              moves=[block_move(n_ens)])
    rng = np.random.default_rng(2)
    start = rng.standard_normal((n_ens * nwalk, ndim))
    start[nwalk:] += 1000.0
    s.run_mcmc(start, 50)
    evaluated = np.concatenate(seen)
    near = np.minimum(np.abs(evaluated[:, 0]), np.abs(evaluated[:, 0] - 1000.0))
    assert np.all(near < 50.0), np.max(near)
    chain = s.get_chain()
    assert np.all(chain[:, :nwalk, 0] < 500.0) and np.all(chain[:, nwalk:, 0] > 500.0)
    assert np.mean(s.acceptance_fraction) > 0.1


def test_the_direct_log_prob_call_equals_emcee_own():
    """The adapter's EnsembleSampler skips emcee's per-element conversion, not its checks."""
    from eorinfer.samplers.emcee import _sampler_class

    def logp(x):
        return -0.5 * np.sum(x**2, axis=1)

    x = np.random.default_rng(0).normal(size=(16, 3))
    ours = _sampler_class()(16, 3, logp, vectorize=True)
    plain = emcee.EnsembleSampler(16, 3, logp, vectorize=True)
    (a, blob_a), (b, blob_b) = ours.compute_log_prob(x), plain.compute_log_prob(x)
    np.testing.assert_array_equal(a, b)
    assert blob_a is None and blob_b is None
    bad = x.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        ours.compute_log_prob(bad)
    nan = _sampler_class()(16, 3, lambda y: np.full(y.shape[0], np.nan), vectorize=True)
    with pytest.raises(ValueError, match="NaN"):
        nan.compute_log_prob(x)
    short = _sampler_class()(16, 3, lambda y: np.zeros(3), vectorize=True)
    with pytest.raises(ValueError, match="16 walkers"):
        short.compute_log_prob(x)
