"""Ensemble moves for several independent emcee ensembles held in one sampler.

The emcee adapter runs ``n_ens`` independent ensembles as the walker blocks of one
:class:`emcee.EnsembleSampler` (block k = walkers ``k * nwalk`` to ``(k + 1) * nwalk - 1``).
:class:`BlockMove` is emcee's red-blue scheme (Foreman-Mackey et al. 2013) applied inside every
block at once: each ensemble is split into ``nsplits`` sets at random, and the walkers of one
set move using only the other sets *of their own ensemble*. The ensembles never see each other;
what they share is one likelihood call per set (a batch ``n_ens`` times larger, whose fixed
cost is paid once), emcee's per-step bookkeeping, the sampler's one random generator and the
choice of move at a step (which does not depend on their states). The proposals are vectorised
over walkers and ensembles (emcee's own loop over walkers, or over ensembles, is what this
replaces):

- :class:`Stretch`: the affine-invariant stretch move (Goodman & Weare 2010), z ~ g(z) on
  [1/a, a] with g ~ 1/sqrt(z), a = 2, factor z^(ndim - 1);
- :class:`DifferentialEvolution`: q = x + gamma (z1 - z2) for two distinct complementary
  walkers, gamma = gamma0 (1 + 1e-5 N(0, 1)), gamma0 = 2.38 / sqrt(2 ndim) (ter Braak 2006;
  Nelson et al. 2014; emcee's ``DEMove``);
- :class:`Snooker`: the DE snooker move (ter Braak & Vrugt 2008): three distinct walkers z,
  z1, z2 (one from each other set), e = (x - z) / |x - z|, q = x + gamma (e . (z1 - z2)) e,
  gamma = 1.7, factor (|q - z| / |x - z|)^(ndim - 1). emcee 3.1.6's ``DESnookerMove`` (the
  newest release) divides by sqrt|x - z| where the unit vector needs |x - z| and halves the
  exponent: its stationary distribution is not the target (measured: variance 0.67 instead of
  1 per dimension on a 6-d standard normal; fixed upstream in dfm/emcee pull request 531, not
  released).

No emcee import: the moves follow emcee's ``Move`` protocol (``propose(model, state)``,
``tune``) and build their states with ``type(state)``.

References
----------
Goodman J., Weare J., 2010, CAMCoS 5, 65. ter Braak C. J. F., 2006, Stat. Comput. 16, 239.
ter Braak C. J. F., Vrugt J. A., 2008, Stat. Comput. 18, 435. Nelson B. et al., 2014, ApJS
210, 11. Foreman-Mackey D. et al., 2013, PASP 125, 306.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class BlockMove:
    """The red-blue scheme inside each of ``n_ens`` walker blocks (see the module docstring).

    Parameters
    ----------
    n_ens : int
        Number of ensembles (equal blocks of walkers).
    nsplits : int
        Sets each ensemble is split into per step.
    """

    nsplits_default = 2

    def __init__(self, n_ens: int, nsplits: int | None = None) -> None:
        self.n_ens = int(n_ens)
        self.nsplits = int(nsplits or self.nsplits_default)

    def tune(self, state: Any, accepted: np.ndarray) -> None:
        """No tuning (emcee calls it only with ``tune=True``)."""

    def proposal(self, s: np.ndarray, others: list[np.ndarray],
                 random: Any) -> tuple[np.ndarray, np.ndarray]:
        """Proposals (n_ens, m, ndim) and ln factors (n_ens, m) for the moving set ``s``.

        ``others``: the other sets of every ensemble, each (n_ens, m_i, ndim).
        """
        raise NotImplementedError

    def propose(self, model: Any, state: Any) -> tuple[Any, np.ndarray]:
        """One step of every ensemble (emcee's ``Move.propose``); the state is updated in place."""
        n_all, ndim = state.coords.shape
        nwalk = n_all // self.n_ens
        labels = np.arange(nwalk) % self.nsplits
        perm = np.argsort(model.random.rand(self.n_ens, nwalk), axis=1)
        sets = labels[perm].reshape(-1)  # a random split of every ensemble
        accepted = np.zeros(n_all, dtype=bool)
        for split in range(self.nsplits):
            blocks = state.coords.reshape(self.n_ens, nwalk, ndim)
            groups = [_members(blocks, sets, j, self.n_ens) for j in range(self.nsplits)]
            q, factors = self.proposal(groups[split], groups[:split] + groups[split + 1:],
                                       model.random)
            q = q.reshape(-1, ndim)  # walker order: block by block, ascending in each
            new_lp, blobs = model.compute_log_prob_fn(q)
            moving = sets == split
            diff = factors.reshape(-1) + new_lp - state.log_prob[moving]
            take = diff > np.log(model.random.rand(q.shape[0]))
            accepted[moving] = take
            rows = np.flatnonzero(moving)[take]
            state.coords[rows] = q[take]
            state.log_prob[rows] = new_lp[take]
            if blobs is not None:
                state.blobs[rows] = blobs[take]
        return state, accepted


def _members(blocks: np.ndarray, sets: np.ndarray, j: int, n_ens: int) -> np.ndarray:
    """The walkers of set ``j`` in every ensemble, shape (n_ens, m_j, ndim)."""
    mask = (sets == j).reshape(n_ens, -1)
    return blocks[mask].reshape(n_ens, -1, blocks.shape[2])


def _pick(c: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """c[k, idx[k, i]] for every ensemble k: (n_ens, n, ndim) from (n_ens, m) indices."""
    return np.take_along_axis(c, idx[:, :, None], axis=1)


class Stretch(BlockMove):
    """The stretch move (Goodman & Weare 2010), scale ``a`` = 2."""

    def __init__(self, n_ens: int, a: float = 2.0) -> None:
        super().__init__(n_ens)
        self.a = float(a)

    def proposal(self, s: np.ndarray, others: list[np.ndarray],
                 random: Any) -> tuple[np.ndarray, np.ndarray]:
        """Stretch about a random complementary walker (see :meth:`BlockMove.proposal`)."""
        c = np.concatenate(others, axis=1)
        n_ens, m, ndim = s.shape
        z = ((self.a - 1.0) * random.rand(n_ens, m) + 1.0) ** 2 / self.a
        partner = _pick(c, random.randint(c.shape[1], size=(n_ens, m)))
        return partner + z[:, :, None] * (s - partner), (ndim - 1.0) * np.log(z)


class DifferentialEvolution(BlockMove):
    """Differential evolution (ter Braak 2006), gamma0 = 2.38 / sqrt(2 ndim), sigma 1e-5."""

    def __init__(self, n_ens: int, sigma: float = 1e-5) -> None:
        super().__init__(n_ens)
        self.sigma = float(sigma)

    def proposal(self, s: np.ndarray, others: list[np.ndarray],
                 random: Any) -> tuple[np.ndarray, np.ndarray]:
        """Step along the difference of two complementary walkers (:meth:`BlockMove.proposal`)."""
        c = np.concatenate(others, axis=1)
        n_ens, m, ndim = s.shape
        first = random.randint(c.shape[1], size=(n_ens, m))
        second = random.randint(c.shape[1] - 1, size=(n_ens, m))
        second += second >= first  # a distinct second walker, uniform
        gamma = 2.38 / np.sqrt(2 * ndim) * (1.0 + self.sigma * random.randn(n_ens, m, 1))
        q = s + gamma * (_pick(c, second) - _pick(c, first))
        return q, np.zeros((n_ens, m))


class Snooker(BlockMove):
    """The DE snooker move (ter Braak & Vrugt 2008), gamma = 1.7, four sets per ensemble."""

    nsplits_default = 4

    def __init__(self, n_ens: int, gamma: float = 1.7) -> None:
        super().__init__(n_ens)
        self.gamma = float(gamma)

    def proposal(self, s: np.ndarray, others: list[np.ndarray],
                 random: Any) -> tuple[np.ndarray, np.ndarray]:
        """Snooker update along x - z (see :meth:`BlockMove.proposal`)."""
        n_ens, m, ndim = s.shape
        w = np.stack([_pick(c, random.randint(c.shape[1], size=(n_ens, m)))
                      for c in others[:3]], axis=2)  # (n_ens, m, 3, ndim)
        order = np.argsort(random.rand(n_ens, m, 3), axis=2)
        w = np.take_along_axis(w, order[..., None], axis=2)
        z, z1, z2 = w[:, :, 0], w[:, :, 1], w[:, :, 2]
        delta = s - z
        norm = np.linalg.norm(delta, axis=2)
        ok = norm > 0  # coinciding walkers (never in practice): the proposal is rejected
        safe = np.where(ok, norm, 1.0)
        e = delta / safe[..., None]
        q = s + self.gamma * np.sum(e * (z1 - z2), axis=2)[..., None] * e
        with np.errstate(divide="ignore"):
            factor = (ndim - 1.0) * (np.log(np.linalg.norm(q - z, axis=2)) - np.log(safe))
        return q, np.where(ok, factor, -np.inf)



class Independence:
    """Independence Metropolis-Hastings, one frozen proposal per ensemble.

    Every walker proposes y' ~ q_k independently of its position y and accepts with
    min(1, p(y') q_k(y) / (p(y) q_k(y'))): for a fixed q_k it is a valid, time-homogeneous
    Metropolis-Hastings kernel that keeps p, and its mixing is set by sup p / q_k, not by the
    ensemble's spread. q_k is the defensive mixture ``prior_share`` x the prior in walker
    coordinates + (1 - ``prior_share``) x a mixture of ``components`` Student t (``df`` = 3,
    scales ``widen`` x the fitted ones), fitted by EM to the positions of ensemble k's own
    walkers during a pilot (:meth:`freeze`, :func:`eorinfer.samplers.mixture.fit_t_mixture`);
    the prior share proposes every part of the prior's support at its prior rate (a plateau
    out to a prior edge included). A single t (``components = 1``) cannot follow a curved
    degeneracy or a peak plus plateau: on the paper example's pilot it is accepted < 1 % of
    the time, the 8-component mixture about 6-8 % (docs/inference.md). Each ensemble's q_k
    comes from its own walkers only, so the ensembles stay independent chains (their
    between-ensemble R-hat keeps its meaning). Until :meth:`freeze` the move is ``fallback``
    (a block move): the pilot steps use the block moves only and are discarded as burn-in.

    Parameters
    ----------
    n_ens : int
        Number of ensembles (equal walker blocks).
    fallback : BlockMove
        The move used before the proposal is frozen.
    prior_draw : callable
        Uniform draws u (n, ndim) in [0, 1) -> prior draws in walker coordinates (n, ndim).
    prior_logpdf : callable
        Walker coordinates (n, ndim) -> ln prior density in walker coordinates (n,).
    prior_share : float
        Share of the prior in every q_k, in (0, 1).
    components : int
        Student t components fitted per ensemble (1: one t at the pilot's mean and
        covariance).
    df, widen : float
        Degrees of freedom and scale factor of the fitted t components.
    """

    def __init__(self, n_ens: int, fallback: BlockMove, prior_draw: Any, prior_logpdf: Any,
                 prior_share: float, components: int = 8, df: float = 3.0,
                 widen: float = 1.2) -> None:
        self.n_ens, self.fallback = int(n_ens), fallback
        self.prior_draw, self.prior_logpdf = prior_draw, prior_logpdf
        self.prior_share, self.df, self.widen = float(prior_share), float(df), float(widen)
        self.components = int(components)
        self.mixture: Any = None  # a TMixture with one mixture per ensemble, once frozen
        self.counts = np.zeros(2, dtype=np.int64)  # proposed, accepted (this process)
        self.prior_counts = np.zeros(2, dtype=np.int64)  # of those, from the prior share

    @property
    def frozen(self) -> bool:
        """True once :meth:`freeze` has fixed the proposals."""
        return self.mixture is not None

    def freeze(self, pilot: np.ndarray) -> None:
        """Fit q_k to the walkers of ensemble k in ``pilot`` (steps, n_ens * walkers, ndim).

        Deterministic in ``pilot``: a resumed run refits the same proposals from its
        checkpointed chain.
        """
        from eorinfer.samplers.mixture import TMixture, fit_t_mixture

        steps, n_all, ndim = pilot.shape
        nwalk = n_all // self.n_ens
        parts = [fit_t_mixture(pilot[:, k * nwalk:(k + 1) * nwalk].reshape(-1, ndim),
                               self.components, widen=self.widen)
                 for k in range(self.n_ens)]
        self.mixture = TMixture.stack(parts, ndim, self.df)

    def log_q(self, y: np.ndarray) -> np.ndarray:
        """ln q_k at walker coordinates y (n_ens, m, ndim) of every ensemble -> (n_ens, m)."""
        assert self.mixture is not None
        n_ens, m, ndim = y.shape
        share = np.where(self.mixture.empty, 1.0, self.prior_share)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            lp = np.asarray(self.prior_logpdf(y.reshape(-1, ndim)), float).reshape(n_ens, m)
            return np.logaddexp(np.log(share) + lp,
                                np.log1p(-share) + self.mixture.logpdf(y))

    def _draw(self, nwalk: int, ndim: int, random: Any) -> tuple[np.ndarray, np.ndarray]:
        """Proposals (n_ens, nwalk, ndim) and which came from the prior share."""
        assert self.mixture is not None
        y = np.asarray(self.prior_draw(random.rand(self.n_ens * nwalk, ndim)), float)
        y = y.reshape(self.n_ens, nwalk, ndim)
        t = self.mixture.rvs(nwalk, random)
        share = np.where(self.mixture.empty, 1.0, self.prior_share)[:, None]
        from_prior = random.rand(self.n_ens, nwalk) < share
        return np.where(from_prior[..., None], y, t), from_prior

    def summary(self) -> dict[str, Any]:
        """Components fitted per ensemble and the acceptance: all, from the prior, fitted."""
        def rate(n: int, acc: int) -> float:
            return acc / n if n else float("nan")

        (n_prop, n_acc), (n_pri, a_pri) = self.counts.tolist(), self.prior_counts.tolist()
        comps = (np.sum(np.isfinite(self.mixture.log_weights), axis=1).tolist()
                 if self.mixture is not None else [])
        return {"fitted_components": comps, "proposed": n_prop,
                "acceptance": rate(n_prop, n_acc), "acceptance_prior": rate(n_pri, a_pri),
                "acceptance_fitted": rate(n_prop - n_pri, n_acc - a_pri)}

    def tune(self, state: Any, accepted: np.ndarray) -> None:
        """No tuning (emcee calls it only with ``tune=True``)."""

    def propose(self, model: Any, state: Any) -> tuple[Any, np.ndarray]:
        """One step of every walker (emcee's ``Move.propose``); the state is updated in place."""
        if self.mixture is None:
            return self.fallback.propose(model, state)
        n_all, ndim = state.coords.shape
        nwalk = n_all // self.n_ens
        q, from_prior = self._draw(nwalk, ndim, model.random)
        # ln q at the current and the proposed positions in one evaluation
        both = self.log_q(np.concatenate([state.coords.reshape(self.n_ens, nwalk, ndim), q],
                                         axis=1))
        ratio = (both[:, :nwalk] - both[:, nwalk:]).reshape(-1)
        q = q.reshape(-1, ndim)
        new_lp, blobs = model.compute_log_prob_fn(q)
        with np.errstate(invalid="ignore"):
            diff = ratio + new_lp - state.log_prob
        take = np.isfinite(new_lp) & (diff > np.log(model.random.rand(n_all)))
        state.coords[take] = q[take]
        state.log_prob[take] = new_lp[take]
        if blobs is not None:
            state.blobs[take] = blobs[take]
        fp = from_prior.reshape(-1)
        self.counts += (n_all, int(np.sum(take)))
        self.prior_counts += (int(np.sum(fp)), int(np.sum(take & fp)))
        return state, take
