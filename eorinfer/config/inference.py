"""Configuration sections of the inference: noise, likelihood, priors, samplers.

The sampler settings are spelled once, in ``[sampler]``, and their defaults live here only:
the adapters (:mod:`eorinfer.samplers`) take theirs from :meth:`SamplerConfig.kwargs_for`,
and a study (``[sbc.sampler]``, ``[compare.sampler]``) overrides the same keys
(:func:`resolve_sampler`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from eorinfer.config.core import build_section, deep_merge, setting, to_dict
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import samplers


@dataclass(frozen=True)
class NoiseConfig:
    """Radiometer noise sigma(nu) = T(nu) eta_max(nu) / sqrt(dnu tau)."""

    eta_max: float | None = setting(None, doc="eta_max for every channel (unset: from design)",
                                    gt=0)
    temperature: Literal["model", "data"] = setting("data", doc="T in the radiometer equation")
    sigma_k: float | None = setting(None, doc="user-given constant sigma (overrides the rest)",
                                    unit="K", gt=0)
    model: Literal["auto", "radiometer", "given", "fit"] = setting(
        "auto", doc="noise model: 'radiometer' (sigma = T eta_max / sqrt(dnu tau)), 'given' "
        "(noise.sigma_k, or a sigma column of the data), 'fit' (the level is a parameter "
        "sigma0_k, see docs/measured.md); 'auto': given when sigma_k is set, else radiometer")
    fit_index: bool = setting(False, doc="noise.model = 'fit': also fit a power law "
                              "sigma(nu) = sigma0_k (nu / foreground.ref_freq_mhz)^sigma_index")
    inject: bool = setting(True, doc="add a noise realisation to the simulated data")
    seed: int = setting(1, doc="seed of the noise realisation")
    radiometer: Literal["exact", "appendix"] = setting(
        "exact", doc="Delta_rel from the exact noise factor of the design (sigma[S] / E[S_sky] "
        "from the voltage covariance, eorinfer.design.exact_noise) or the Appendix's eta_max "
        "('appendix' reproduces the paper)")
    receiver_temperature_k: float | tuple[tuple[float, ...], ...] = setting(
        250.0, doc="uncorrelated receiver noise per antenna: a number, or [[freq_mhz, T_K], ...] "
        "interpolated in frequency; default 250 K, the LWA front end (Hicks et al. 2012); 0 is "
        "the paper's sky-dominated assumption", unit="K")

    def check(self, prefix: str) -> None:
        """The receiver temperature is >= 0 K, or a table with increasing frequencies."""
        t = self.receiver_temperature_k
        if isinstance(t, float):
            ok = t >= 0  # finite already: config.core rejects inf and nan
        else:
            rows = [tuple(r) for r in t]
            ok = bool(rows) and all(len(r) == 2 and r[1] >= 0 for r in rows) and all(
                b[0] > a[0] for a, b in zip(rows, rows[1:]))
        if not ok:
            raise ConfigError(f"{prefix}.receiver_temperature_k", t,
                              "a temperature >= 0 K or a table of [freq_mhz, T_K] rows with "
                              "increasing frequencies and T >= 0")


@dataclass(frozen=True)
class LikelihoodConfig:
    """Likelihood options."""

    marginalise_foreground: bool = setting(False, doc="analytic marginalisation of the "
                                           "foreground coefficients")
    importance_samples: int = setting(64, doc="importance draws correcting the linearised "
                                      "log-polynomial marginal (0 = Laplace only)", ge=0)
    importance_seed: int = setting(7, doc="seed of the fixed (common) importance draws")
    importance_tolerance: float = setting(
        1e-3, doc="skip the per-call importance correction when its size, measured once at "
        "the fit of the data with 4096 draws, is below this (nats; 0 = always apply)", ge=0.0)
    lst_bins: int = setting(
        0, doc="LST-resolved joint fit of K bins: one 21 cm signal, the foreground "
        "coefficients of each bin its own (eorinfer.inference.joint_lst); 0 = the 24 h average "
        "(the plain fit), 1 = the 24 h average as one bin (equal to the plain fit), K >= 2 "
        "needs observation.lst_bins = K (mock data) or data with K LST bins (netCDF cube or "
        "the lst_h text format); fit, run, compare, sbc and tolerance take it", ge=0)
    lst_noise: Literal["exact", "day"] = setting(
        "exact", doc="noise factor F_k of each LST bin (sigma_k = T_k F_k sqrt(K) / sqrt(dnu "
        "tau)): 'exact' = that of the bin's own sky (a design's from its weights and the sky at "
        "the bin, about K times the 24 h mean-sky cost; a single element's 1 + T_rcv / T_k; a "
        "given noise.eta_max or the appendix's eta_max as they are), 'day' = the 24 h factor "
        "in every bin")


@dataclass(frozen=True)
class PriorSpec:
    """One prior: ``{dist = "uniform", min = ..., max = ...}`` and friends."""

    dist: Literal["uniform", "loguniform", "normal", "fixed", "auto_foreground",
                  "smooth_foreground"] = setting(
        "uniform", doc="distribution: 'uniform' (min, max), 'loguniform' (min > 0, max), "
        "'normal' (mean, sd), 'fixed' (value); only as [priors.foreground]: "
        "'smooth_foreground' (data-independent, the "
        "default of the shipped analyses): normal priors from the physics of a smooth sky "
        "spectrum, sd scaled by width (see eorinfer.inference.build); 'auto_foreground': "
        "normal priors centred on the least-squares fit to the same data, sd = width x the "
        "least-squares sd (empirical Bayes: Bayes factors then follow width)")
    min: float | None = setting(None, doc="lower bound (uniform, loguniform), in the "
                                "parameter's unit")
    max: float | None = setting(None, doc="upper bound (uniform, loguniform), in the "
                                "parameter's unit")
    mean: float | None = setting(None, doc="mean (normal; smooth_foreground: typical sky "
                                 "temperature at foreground.ref_freq_mhz, K)")
    sd: float | None = setting(None, doc="standard deviation (normal)", gt=0)
    value: float | None = setting(None, doc="the value a 'fixed' parameter is held at")
    width: float | None = setting(None, doc="prior sd in units of the least-squares sd "
                                  "(auto_foreground)", gt=0)

    def check(self, prefix: str) -> None:
        """Each distribution needs its own keys."""
        if self.dist in ("uniform", "loguniform"):
            if self.min is None or self.max is None:
                given = {k: v for k, v in (("min", self.min), ("max", self.max)) if v is not None}
                missing = "max" if self.min is not None else "min"
                what = (f"only {', '.join(f'{k} = {v:g}' for k, v in given.items())} was given"
                        if given else "neither was given")
                raise ConfigError(f"{prefix}.{missing}", None,
                                  f"a value: a {self.dist} prior needs both min and max "
                                  f"({what}; give the other too, e.g. --set {prefix}.{missing}"
                                  "=...)")
            if not self.min < self.max:
                raise ConfigError(f"{prefix}.min", self.min, f"a value < max = {self.max}")
            if self.dist == "loguniform" and self.min <= 0:
                raise ConfigError(f"{prefix}.min", self.min, "a value > 0 for loguniform")
        elif self.dist == "normal" and (self.mean is None or self.sd is None):
            missing = "mean" if self.mean is None else "sd"
            raise ConfigError(f"{prefix}.{missing}", None, "a value: a normal prior needs both "
                              "mean and sd")
        elif self.dist == "fixed" and self.value is None:
            raise ConfigError(prefix, {"dist": "fixed"}, "a value")
        elif self.dist in ("auto_foreground", "smooth_foreground"):
            if not prefix.endswith("foreground"):
                raise ConfigError(f"{prefix}.dist", self.dist,
                                  f"'{self.dist}' only in the [priors.foreground] table")
            if self.width is None and self.dist == "auto_foreground":
                raise ConfigError(prefix, {"dist": self.dist}, "a width (in least-squares sd)")
            if self.mean is not None and self.dist == "smooth_foreground" and self.mean <= 0:
                raise ConfigError(f"{prefix}.mean", self.mean, "a sky temperature > 0 K at "
                                  "foreground.ref_freq_mhz")


@dataclass(frozen=True)
class EmceeAdvanced:
    """emcee settings no analysis should need to change (``[sampler.emcee.advanced]``)."""

    log_space: bool = setting(
        True, doc="walk in ln x for parameters with a log-uniform prior (the stretch move is "
        "affine-invariant, not invariant under ln; results are reported in x)")
    independence_pilot: int = setting(2000, doc="steps of block moves only before the "
                                      "independence proposals are fitted and frozen (always "
                                      "discarded as burn-in)", ge=10)
    independence_prior_share: float = setting(0.3, doc="share of the prior in each independence "
                                              "proposal (covers the whole prior support)",
                                              gt=0, lt=1)
    independence_refits: int = setting(0, doc="stages of independence_pilot steps after the "
                                       "pilot, each run with the proposal so far and ending in "
                                       "a refit to its walkers (all discarded as burn-in)", ge=0)
    independence_components: int = setting(8, doc="Student t components of each independence "
                                           "proposal, fitted by EM to the pilot (1: one t)",
                                           ge=1)


@dataclass(frozen=True)
class EmceeConfig:
    """emcee settings."""

    walkers: int = setting(32, doc="walkers per ensemble", ge=2)
    steps: int = setting(3000, doc="maximum steps per walker (the exact length with "
                         "until_converged = false)", ge=1)
    ensembles: int = setting(4, doc="independent ensembles started over-dispersed (>= 2 for a "
                             "between-ensemble R-hat)", ge=1)
    until_converged: bool = setting(True, doc="run in chunks until the convergence verdict "
                                    "holds (R-hat < 1.01, bulk/tail ESS >= 400, tau stable to "
                                    "2 %, length > 50 tau_max), or steps / max_wall_s")
    check_every: int = setting(500, doc="steps before the first convergence check and the "
                               "smallest interval between checks (later ones come every 10 % "
                               "of the length so far)", ge=10)
    max_wall_s: float | None = setting(None, doc="stop after this wall time (unset: no "
                                       "limit)", unit="s", gt=0)
    start: Literal["prior", "widened", "optimum"] = setting(
        "prior", doc="'prior': every walker a prior draw (over-dispersed over the whole prior); "
        "'widened': the ball at the maximum a posteriori widened 10 x (over-dispersed about "
        "that mode only; faster burn-in); 'optimum': that small ball (R-hat less meaningful)")
    ess_min: float = setting(400.0, doc="bulk and tail ESS required for 'converged'", gt=0)
    burn: int | None = setting(None, doc="burn-in steps (unset: from the autocorrelation time)",
                               ge=0)
    thin: int | None = setting(None, doc="thinning (unset: from the autocorrelation time)", ge=1)
    moves: Literal["stretch", "de"] = setting(
        "stretch", doc="proposal: 'stretch' (Goodman & Weare) or 'de' (80 % differential "
        "evolution + 20 % DE snooker, better for broad, non-Gaussian posteriors)")
    independence: float = setting(
        0.0, doc="share of steps that are an independence Metropolis-Hastings move from a "
        "proposal frozen after the pilot (prior + a Student-t mixture fitted to each ensemble's "
        "own pilot walkers); 0: off", ge=0, lt=1)
    advanced: EmceeAdvanced = setting(default_factory=EmceeAdvanced)


@dataclass(frozen=True)
class DynestyAdvanced:
    """dynesty settings no analysis should need to change (``[sampler.dynesty.advanced]``)."""

    mcse_replicates: int = setting(100, doc="simulated replicate runs (dynesty's "
                                   "resample_run + jitter_run) behind the MC errors and ESS",
                                   ge=2)


@dataclass(frozen=True)
class DynestyConfig:
    """dynesty settings."""

    nlive: int = setting(400, doc="live points", ge=2)
    dynamic: bool = setting(False, doc="dynamic nested sampling")
    bound: Literal["multi", "single", "balls", "cubes", "none"] = setting(
        "multi", doc="dynesty's bounding distribution of the live points")
    sample: Literal["auto", "unif", "rwalk", "slice", "rslice"] = setting(
        "auto", doc="dynesty's way of drawing a new live point inside the bound ('auto': "
        "dynesty chooses from the dimension)")
    dlogz: float = setting(0.1, doc="stopping criterion", gt=0)
    maxcall: int | None = setting(None, doc="stop after this many likelihood calls (unset: no "
                                  "limit; the verdict then says the run was capped)", ge=1)
    ess_min: float = setting(400.0, doc="Kish ESS required for 'converged'; a parameter "
                             "whose ESS from its MC errors is below it is called IMPRECISE",
                             gt=0)
    runs: int = setting(1, doc="independent runs of nlive / runs live points each, merged; "
                        "with >= 2 the MC errors include their spread (sees correlated live "
                        "points that the replicate runs miss)", ge=1)
    advanced: DynestyAdvanced = setting(default_factory=DynestyAdvanced)


def check_dynesty_runs(nlive: int, runs: int, dynamic: bool, ndim: int,
                       key: str = "sampler.dynesty.runs") -> None:
    """Refuse ``runs`` independent runs that leave a run too few live points (or are dynamic).

    Each of the ``runs`` runs gets nlive // runs live points, at least 2 ndim + 2 for ``ndim``
    sampled parameters. Called before any work (the fit's preflight) and by the adapter.
    """
    if runs > 1 and dynamic:
        raise ConfigError(key, runs, "1 for a dynamic run")
    need = 2 * ndim + 2
    if nlive // runs < need:
        raise ConfigError(key, runs, f"at most nlive / {need} (each run needs >= {need} live "
                          f"points for {ndim} parameters; nlive = {nlive})")


def check_referee_runs(draws: int, runs: int, key: str = "sampler.referee.runs") -> None:
    """Refuse ``runs`` independent referee runs that leave a run fewer than 100 draws.

    Called before any work (the fit's preflight) and by the referee itself.
    """
    if int(runs) < 1 or int(draws) < 100 * int(runs):
        raise ConfigError(key, runs, f"an integer >= 1 with at least 100 draws per run "
                          f"(draws = {draws})")


@dataclass(frozen=True)
class RefereeAdvanced:
    """Referee settings no analysis should need to change (``[sampler.referee.advanced]``)."""

    prior_share: float = setting(0.3, doc="share of the prior itself in the proposal mixture",
                                 gt=0, lt=1)
    df: float = setting(3.0, doc="degrees of freedom of the Student t components", gt=0)
    widen: float = setting(2.0, doc="scale factor of the Laplace covariance of the first "
                           "stage's t components", gt=0)
    widen_fit: float = setting(1.3, doc="scale factor of the t components fitted to the "
                               "weighted draws of each adaptive stage", gt=0)
    n_search: int = setting(10000, doc="prior draws searched for the optimisers' starts", ge=1)
    n_stages: int = setting(8, doc="adaptive importance-sampling stages", ge=1)
    n_starts: int = setting(4, doc="distinct starts (the best far-apart search draws) polished "
                            "into local optima, one t component at each", ge=1)
    components: int = setting(8, doc="most t components of the mixture fitted in each "
                              "adaptive stage", ge=1)
    anneal_ess: float = setting(0.1, doc="Kish ESS, as a share of one stage's draws, that the "
                                "tempered weights of each stage's fit keep (sets beta)",
                                gt=0, le=1)


@dataclass(frozen=True)
class RefereeConfig:
    """The independent importance-sampling referee (:mod:`eorinfer.samplers.referee`)."""

    run: bool = setting(False, doc="also run the referee (defensive-mixture importance "
                        "sampling with Pareto-smoothed weights) and compare every sampler "
                        "with it")
    draws: int = setting(80000, doc="proposal draws (likelihood calls)", ge=100)
    advanced: RefereeAdvanced = setting(default_factory=RefereeAdvanced)
    runs: int = setting(1, doc="independent runs sharing the draws, merged; their spread bounds "
                        "the MC errors of the moments and ln Z from below", ge=1)
    ess_min: float = setting(400.0, doc="Kish ESS required for 'converged'", gt=0)


@dataclass(frozen=True)
class SamplerConfig:
    """Sampler selection and shared settings."""

    name: str = setting("both", doc="emcee, dynesty, both (emcee and dynesty), an "
                        "eorinfer.samplers entry point or 'package.module:Name'")
    seed: int = setting(42, doc="seed of the samplers (walker starts, moves, live points)")
    pool: int = setting(1, doc="worker processes (1 = serial)", ge=1)
    concurrent: bool = setting(True, doc="when both samplers run (and pool = 1), run dynesty "
                               "and the referee in a second process beside emcee if a second "
                               "core is usable; the results are the same as one after another")
    progress: bool = setting(True, doc="show the samplers' progress on stderr")
    checkpoint_every_s: float = setting(60.0, doc="checkpoint interval", unit="s", gt=0)
    remedy: Literal["none", "rerun"] = setting(
        "none", doc="when emcee and dynesty disagree: 'rerun' reruns the sampler with the worse "
        "diagnostics once, stronger (dynesty: twice the live points and rslice; emcee: twice "
        "the steps and DE moves), and recomputes the verdicts")
    emcee: EmceeConfig = setting(default_factory=EmceeConfig)
    dynesty: DynestyConfig = setting(default_factory=DynestyConfig)
    referee: RefereeConfig = setting(default_factory=RefereeConfig)

    def check(self, prefix: str) -> None:
        """``name``: emcee, dynesty, both (free) or a plug-in adapter keeping the contract."""
        samplers.validate(self.name, f"{prefix}.name" if prefix else "name", also=("both",))

    def kwargs_for(self, name: str) -> dict[str, Any]:
        """The keyword arguments of the adapter ``name`` these settings give.

        This is the one table from configuration keys to adapter arguments: the factory
        (:func:`eorinfer.samplers.from_config`) builds adapters with it, and the adapters'
        defaults are ``SamplerConfig().kwargs_for(name)``.

        Parameters
        ----------
        name : {"emcee", "dynesty", "referee"}

        Returns
        -------
        dict
        """
        if name in ("emcee", "dynesty"):
            section = self.emcee if name == "emcee" else self.dynesty
            return {**_fields(section), "checkpoint_every": self.checkpoint_every_s}
        if name == "referee":
            kw = _fields(self.referee)
            del kw["run"]
            kw["n_draws"] = kw.pop("draws")
            return kw
        raise ConfigError("sampler.name", name, "'emcee', 'dynesty' or 'referee'")


STUDY_SAMPLER_KEYS = ("checkpoint_every_s", "dynesty", "emcee")


def _fields(section: Any) -> dict[str, Any]:
    """A section's settings by name, its ``advanced`` sub-table flattened into them."""
    out = {f.name: getattr(section, f.name) for f in dataclasses.fields(section)
           if f.name != "advanced"}
    if hasattr(section, "advanced"):
        out.update(_fields(section.advanced))
    return out


def resolve_sampler(base: SamplerConfig, overrides: Mapping[str, Any] | None = None,
                    section: str = "sampler") -> SamplerConfig:
    """``base`` with a study's overrides (same keys as ``[sampler]``) applied and validated.

    Parameters
    ----------
    base : SamplerConfig
        The ``[sampler]`` section.
    overrides : mapping, optional
        Nested tables, e.g. ``{"dynesty": {"nlive": 150}}``.
    section : str
        Dotted name of the overrides, used in error messages (e.g. ``"sbc.sampler"``).

    Returns
    -------
    SamplerConfig

    Raises
    ------
    ConfigError
        Naming the first unknown key or bad value as ``<section>.<key>``.
    """
    if not overrides:
        return base
    return build_section(SamplerConfig, deep_merge(to_dict(base), overrides), section)


def check_study_sampler(overrides: Mapping[str, Any], section: str) -> None:
    """A study's ``[<study>.sampler]``: only the keys a study may override, each valid.

    Raises
    ------
    ConfigError
        Naming the key, e.g. ``sbc.sampler.emcee.walkerz``.
    """
    for key, value in overrides.items():
        if key not in STUDY_SAMPLER_KEYS:
            raise ConfigError(f"{section}.{key}", value, "a key a study may override: "
                              f"{', '.join(STUDY_SAMPLER_KEYS)} (the rest of [sampler] "
                              "applies as it is)")
    resolve_sampler(SamplerConfig(), overrides, section)
