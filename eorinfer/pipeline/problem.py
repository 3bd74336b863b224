"""From a configuration and a spectrum to a :class:`Problem`: the public ``eorinfer.Problem``.

:class:`Problem` here is :class:`eorinfer.inference.build.Problem` with the configuration's
constructor, :meth:`Problem.from_config`; configurations are read at this layer only.

Foreground priors
-----------------
Each coefficient ``a0 .. an`` needs a prior, like every parameter. Instead of writing them
one by one, ``[priors.foreground] dist = "auto_foreground", width = W`` gives every
coefficient a normal prior centred on the weighted least-squares fit of the foreground
family to the data, with sd = W times that fit's standard error. The resolved values are
returned (``Problem.resolved_priors``) and stored in ``config_complete.toml`` under
``[meta.resolved_priors]`` and in the result files. A coefficient prior written explicitly
(``[priors.a3]``) overrides the automatic one. Note that the automatic prior is centred using
the data: it is an empirical-Bayes convenience; choose W large (the paper example uses 1000): the
least-squares fit absorbs much of the 21 cm signal, so the true coefficients can lie a hundred or
more standard errors away from it (with W = 30 a 150 mK trough came out at -76 +- 15 mK).
Because that prior's centre and width follow the data, ln Z falls by about 2.3 nats per
coefficient per decade of W, and degree comparisons follow W rather than the data.

The data-independent default is ``[priors.foreground] dist = "smooth_foreground"`` (width
W = 1 unless given, ``mean`` = T_ref, default 3000 K): physically motivated ranges for a
smooth synchrotron-dominated sky spectrum, fixed before seeing the data (only the frequency
grid enters, through x_max = max |ln(nu / nu_0)| over the band):

========  =========================================  ======================================
coeff.    logpoly (ln T = sum a_i x^i)               linlog (T = (nu/nu_0)^beta sum a_i x^i)
========  =========================================  ======================================
a0        N(ln T_ref, 2 W)  (T at nu_0 within e^2)   N(T_ref, T_ref W)  [K]
a1        N(-2.5, 0.5 W)   (spectral index)          N(0, 0.5 T_ref W)  [K]
a_i, i>1  N(0, 0.1 W / x_max^i)  (each term within   N(0, 0.1 T_ref W / x_max^i)  [K]
          10 % of T across the band)
========  =========================================  ======================================

Both models of a Bayes factor between 21 cm models then share the same proper prior, whose
Occam factor cancels as long as the data, not the prior, pin the coefficients;
``eorinfer compare`` reports ln B at W / 10, W and 10 W to show whether that holds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.config import AnalysisConfig
from eorinfer.errors import ConfigError
from eorinfer.inference.build import Problem as _Problem
from eorinfer.inference.build import smooth_foreground_priors
from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Normal, Prior, PriorSet, Uniform, prior_from_spec
from eorinfer.products.observed import LSTSpectra, ObservedSpectrum


class Problem(_Problem):
    """Everything a sampler run needs, with the configuration's constructor.

    :class:`eorinfer.inference.build.Problem` (data, signal, foreground, noise, priors and
    likelihood; :meth:`from_objects`, :meth:`fingerprint`) plus :meth:`from_config`.
    """

    @classmethod
    def from_config(cls, cfg: AnalysisConfig, data: ObservedSpectrum | None = None, *,
                    design: Any = None) -> Problem:
        """The problem a configuration describes, on ``data``.

        Parameters
        ----------
        cfg : AnalysisConfig
            ``foreground``, ``signal``, ``noise``, ``likelihood``, ``priors`` (and, without
            ``data``, everything the simulator needs).
        data : ObservedSpectrum, optional
            The spectrum to fit; default: the mock data of the configuration
            (:func:`eorinfer.pipeline.observed_data.mock_data`: simulated sky, injected signal,
            seeded noise).
        design : DesignProduct, optional
            The station design the mock data's beam needs (``beam.kind = "station"``); the
            design is an input here, never run.

        Returns
        -------
        Problem
        """
        if data is None:
            from eorinfer.pipeline.observed_data import mock_data

            data = mock_data(cfg, design=design)
        return build_problem(cfg, data)


def problem_from_run(fit_dir: str | Path) -> Problem:
    """The problem of a finished fit folder: its ``config_complete.toml`` on its ``observed.nc``.

    Parameters
    ----------
    fit_dir : path
        A folder written by :func:`eorinfer.pipeline.fit.fit`.

    Returns
    -------
    Problem
    """
    from eorinfer.config import read_config_complete
    from eorinfer.pipeline.observed_data import read_spectrum_data

    d = Path(fit_dir)
    cfg, _ = read_config_complete(d / "config_complete.toml")
    return build_problem(cfg, read_spectrum_data(d / "observed.nc", cfg))


def make_signal(cfg: AnalysisConfig) -> Any:
    """The configured 21 cm model (None for ``signal.model = "none"``)."""
    if cfg.signal.model == "none":
        return None
    from eorinfer.signal.registry import signal_from_config

    model, _ = signal_from_config(cfg.signal)
    return model


def signal_priors(cfg: AnalysisConfig, signal: Any) -> dict[str, Prior]:
    """Priors of the 21 cm parameters: ``[priors.<name>]``, else (plug-ins) their bounds.

    A built-in model needs a prior for every parameter. A plug-in model's parameter without
    one gets a uniform prior over its declared bounds (``ParamSpec.lower`` / ``upper``) when
    both are finite, so a plug-in's own parameter table is enough to fit it.

    Parameters
    ----------
    cfg : AnalysisConfig
        ``priors`` and ``signal.model``.
    signal : SignalModel or None
        The configured model (None: no 21 cm term).

    Returns
    -------
    dict of str -> Prior
        In the model's parameter order.

    Raises
    ------
    ConfigError
        Naming the first parameter without a prior.
    """
    from eorinfer.utils.registry import signals

    specs = tuple(getattr(signal, "params", ())) if signal is not None else ()
    plugin = not signals.is_builtin(cfg.signal.model)
    out: dict[str, Prior] = {}
    for spec in specs:
        if spec.name in cfg.priors:
            out[spec.name] = prior_from_spec(cfg.priors[spec.name], f"priors.{spec.name}")
        elif plugin and np.isfinite(spec.lower) and np.isfinite(spec.upper):
            out[spec.name] = Uniform(float(spec.lower), float(spec.upper))
        else:
            names = ", ".join(p.name for p in specs)
            raise ConfigError(f"priors.{spec.name}", None,
                              "a prior for every 21 cm parameter (use dist = \"fixed\" to hold "
                              f"one): {names}" + ("" if not plugin else
                                                  " (a plug-in's parameter with finite "
                                                  "bounds defaults to uniform over them)"))
    return out


def foreground_priors(cfg: AnalysisConfig, fg: ForegroundBasis,
                      data: ObservedSpectrum) -> list[Prior]:
    """Priors of the foreground coefficients.

    Explicit ones, else ``[priors.foreground]``, else the data-independent
    ``smooth_foreground`` default with W = 1.

    Raises
    ------
    ConfigError
        If a coefficient has neither.
    """
    group = cfg.priors.get("foreground")
    auto: list[Prior] | None = None
    if group is None:  # the documented, data-independent default
        auto = smooth_foreground_priors(fg)
    else:
        if group.dist == "smooth_foreground":
            auto = smooth_foreground_priors(fg, 1.0 if group.width is None else group.width,
                                            3000.0 if group.mean is None else group.mean)
        elif group.dist != "auto_foreground":
            raise ConfigError("priors.foreground.dist", group.dist,
                              "'smooth_foreground' or 'auto_foreground'")
        else:
            coeffs, cov = fg.least_squares(data.t_k, data.sigma_k)
            sd = np.sqrt(np.diag(cov))
            auto = [Normal(float(m), float(group.width * s))
                    for m, s in zip(coeffs, sd, strict=True)]
    out: list[Prior] = []
    for i, name in enumerate(fg.param_names):
        if name in cfg.priors:
            out.append(prior_from_spec(cfg.priors[name], f"priors.{name}"))
        elif auto is not None:
            out.append(auto[i])
        else:
            raise ConfigError(f"priors.{name}", None, "a prior for every foreground coefficient"
                              ": [priors.foreground] dist = \"auto_foreground\", width = 1000, "
                              f"or [priors.{name}] ...")
    return out


def build_problem(cfg: AnalysisConfig, data: ObservedSpectrum | LSTSpectra) -> Problem:
    """The likelihood and priors of a configuration on a spectrum.

    Parameters
    ----------
    cfg : AnalysisConfig
        ``foreground``, ``signal``, ``noise``, ``likelihood``, ``priors``.
    data : ObservedSpectrum or LSTSpectra
        K LST bins (or ``likelihood.lst_bins`` >= 1) give the joint problem of
        :func:`joint_problem`.

    Returns
    -------
    Problem

    Raises
    ------
    ConfigError
        For a parameter without a prior, a prior on an unknown parameter, or an option
        combination that is not supported.
    """
    if isinstance(data, LSTSpectra) or cfg.likelihood.lst_bins >= 1:
        return _joint_problem(cfg, data)
    return _spectrum_problem(cfg, data)


def _spectrum_problem(cfg: AnalysisConfig, data: ObservedSpectrum) -> Problem:
    """:func:`build_problem` of one spectrum (the 24 h fit, or one LST bin)."""
    if cfg.foreground.model == "regions":  # the instrument's templates: assemble_regions
        from eorinfer.pipeline.assemble_regions import regions_problem

        signal = make_signal(cfg)
        return Problem(**regions_problem(cfg, data, signal, signal_priors(cfg, signal)))
    fg = ForegroundBasis(data.freq_mhz, cfg.foreground.model, cfg.foreground.degree,
                         cfg.foreground.ref_freq_mhz, cfg.foreground.beta)
    sky = SkyModel(data.freq_mhz, fg, make_signal(cfg))
    fg_pri = foreground_priors(cfg, fg, data)
    names = set(sky.param_names) | {"foreground"}
    if cfg.noise.model == "fit":
        from eorinfer.inference.noisefit import noise_param_names

        names |= set(noise_param_names(cfg.noise.fit_index))
    unknown = [k for k in cfg.priors if k not in names]
    if unknown:
        raise ConfigError(f"priors.{unknown[0]}", "", "a parameter of the model: "
                          f"{', '.join(sky.param_names)} (or 'foreground')")
    sig_pri = signal_priors(cfg, sky.signal)
    if getattr(fg.model, "profile", False):  # maxsmooth: the coefficients are profiled
        return _profile_problem(cfg, data, sky, fg_pri, sig_pri)
    marg = bool(cfg.likelihood.marginalise_foreground)
    if cfg.noise.model == "fit":
        return _fitted_noise_problem(cfg, data, fg, sky, fg_pri, sig_pri, marg)
    temperature = cfg.noise.temperature
    sigma_given = cfg.noise.sigma_k is not None
    if marg:
        if temperature == "model" and not sigma_given:
            raise ConfigError("noise.temperature", "model", "'data' when "
                              "likelihood.marginalise_foreground = true (sigma must not "
                              "depend on the foreground coefficients)")
        sigma = (np.full(data.t_k.shape, float(cfg.noise.sigma_k)) / _root_weights(data)
                 if sigma_given else data.t_k * data.rel_noise)
        if data.meta.get("measured") and data.meta.get("noise_model") == "given":
            sigma = np.asarray(data.sigma_k, float)  # the file's sigma column, weighted
        like: Any = MarginalLikelihood(data.t_k, sky, sigma, fg_pri,
                                       cfg.likelihood.importance_samples,
                                       cfg.likelihood.importance_seed,
                                       cfg.likelihood.importance_tolerance)
        priors = PriorSet(like.param_names, sig_pri)  # type: ignore[arg-type]
    else:
        if data.meta.get("measured") and data.meta.get("noise_model") == "given":
            like = GaussianLikelihood(data.freq_mhz, data.t_k, sky,
                                      sigma_k=np.asarray(data.sigma_k, float))
        elif sigma_given:
            like = GaussianLikelihood(data.freq_mhz, data.t_k, sky,
                                      sigma_k=np.full(data.t_k.shape, float(cfg.noise.sigma_k))
                                      / _root_weights(data))
        else:
            like = GaussianLikelihood(data.freq_mhz, data.t_k, sky, rel_noise=data.rel_noise,
                                      temperature=temperature)
        allp: dict[str, Prior] = {**sig_pri}  # type: ignore[dict-item]
        allp.update(dict(zip(fg.param_names, fg_pri, strict=True)))
        priors = PriorSet(sky.param_names, allp)
    resolved = PriorSet(sky.param_names, {**sig_pri, **dict(zip(fg.param_names, fg_pri,
                                                                 strict=True))}).describe()
    return Problem(likelihood=like, priors=priors, sky_model=sky, data=data, marginalised=marg,
                   fg_priors=tuple(fg_pri), resolved_priors=resolved)


def _profile_problem(cfg: AnalysisConfig, data: ObservedSpectrum, sky: SkyModel,
                     fg_pri: list[Prior], sig_pri: dict[str, Any]) -> Problem:
    """A maximally smooth foreground: the profile likelihood of the 21 cm parameters.

    See :mod:`eorinfer.foreground.maxsmooth`; the coefficients are set to their constrained
    best fit for each 21 cm parameter vector (a profile, not a marginal), noise fixed.
    """
    from eorinfer.foreground.maxsmooth import MaxSmoothProfileLikelihood

    if cfg.noise.model == "fit" or cfg.noise.temperature == "model":
        raise ConfigError("foreground.model", cfg.foreground.model, "a family other than "
                          "'maxsmooth' with noise.model = 'fit' or noise.temperature = "
                          "'model' (its profile likelihood needs a fixed sigma)")
    if cfg.noise.sigma_k is not None:
        sigma = np.full(data.t_k.shape, float(cfg.noise.sigma_k)) / _root_weights(data)
    elif data.meta.get("measured") and data.meta.get("noise_model") == "given":
        sigma = np.asarray(data.sigma_k, float)
    else:
        sigma = data.t_k * data.rel_noise
    like = MaxSmoothProfileLikelihood(data.t_k, sky, sigma)
    fg = sky.foreground
    resolved = PriorSet(sky.param_names, {**sig_pri, **dict(zip(fg.param_names, fg_pri,
                                                                 strict=True))}).describe()
    return Problem(likelihood=like, priors=PriorSet(like.param_names, sig_pri), sky_model=sky,
                   data=data, marginalised=True, fg_priors=tuple(fg_pri),
                   resolved_priors=resolved)


def _root_weights(data: ObservedSpectrum) -> np.ndarray:
    from eorinfer.inference.measured import weights_of

    return np.sqrt(weights_of(data))


def noise_priors(cfg: AnalysisConfig) -> dict[str, Prior]:
    """Priors of the fitted noise parameters: ``[priors.<name>]``, else the defaults.

    See :data:`eorinfer.inference.noisefit.DEFAULT_NOISE_PRIORS`.
    """
    from eorinfer.inference.noisefit import DEFAULT_NOISE_PRIORS, noise_param_names

    return {n: prior_from_spec(cfg.priors[n], f"priors.{n}") if n in cfg.priors
            else DEFAULT_NOISE_PRIORS[n] for n in noise_param_names(cfg.noise.fit_index)}


def _fitted_noise_problem(cfg: AnalysisConfig, data: ObservedSpectrum, fg: ForegroundBasis,
                          sky: SkyModel,
                          fg_pri: list[Prior], sig_pri: dict[str, Any], marg: bool) -> Problem:
    """The likelihood and priors with the noise level as a parameter (noise.model = 'fit')."""
    from eorinfer.inference.measured import weights_of
    from eorinfer.inference.noisefit import FittedNoiseLikelihood, NoiseMarginalLikelihood

    noise_pri = noise_priors(cfg)
    w = weights_of(data)
    ref = cfg.foreground.ref_freq_mhz
    like: Any
    if marg:
        like = NoiseMarginalLikelihood(data.t_k, sky, w, fg_pri, ref, cfg.noise.fit_index)
        priors = PriorSet(like.param_names, {**sig_pri, **noise_pri})  # type: ignore[dict-item]
    else:
        like = FittedNoiseLikelihood(data.freq_mhz, data.t_k, sky, w, ref, cfg.noise.fit_index)
        allp: dict[str, Prior] = {**sig_pri, **dict(zip(fg.param_names, fg_pri, strict=True)),
                                  **noise_pri}  # type: ignore[dict-item]
        priors = PriorSet(like.param_names, allp)
    names = tuple(sky.param_names) + tuple(noise_pri)
    resolved = PriorSet(names, {**sig_pri, **dict(zip(fg.param_names, fg_pri, strict=True)),
                                **noise_pri}).describe()  # type: ignore[dict-item]
    return Problem(likelihood=like, priors=priors, sky_model=sky, data=data, marginalised=marg,
                   fg_priors=tuple(fg_pri), resolved_priors=resolved)


def _joint_problem(cfg: AnalysisConfig, data: ObservedSpectrum | LSTSpectra) -> Problem:
    """:func:`joint_problem` after checking the data against ``likelihood.lst_bins``."""
    want = int(cfg.likelihood.lst_bins)
    if not isinstance(data, LSTSpectra):
        if want >= 2:
            raise ConfigError("likelihood.lst_bins", want, f"data with {want} LST bins (mock "
                              "data with observation.lst_bins = K, or a netCDF with an lst "
                              "dimension); this spectrum is a 24 h average (use 0 or 1)")
        from eorinfer.pipeline.observed_data import as_lst_spectra

        data = as_lst_spectra(data)
    if data.n_bins != want:
        raise ConfigError("likelihood.lst_bins", want, f"{data.n_bins}, the LST bins of the "
                          "data (an LST-resolved spectrum is fitted jointly)")
    return joint_problem(cfg, data)


def joint_problem(cfg: AnalysisConfig, data: LSTSpectra) -> Problem:
    """The LST-resolved joint problem: one 21 cm signal, foreground coefficients per bin.

    Each bin's problem is the 24 h one of :func:`build_problem` on that bin (its own sigma,
    foreground priors from ``[priors.foreground]`` / ``[priors.a<i>]`` on that bin); the
    likelihood is their :class:`~eorinfer.inference.joint_lst.JointLSTLikelihood`. The 21 cm
    priors appear once; without the marginalisation each bin's coefficients are parameters
    ``a<i>_lst<k>`` with that bin's priors. K = 1 keeps the one bin's likelihood, priors
    and resolved priors, so its fit equals the 24 h fit bitwise.

    Parameters
    ----------
    cfg : AnalysisConfig
    data : LSTSpectra

    Returns
    -------
    Problem
        ``data`` is the :class:`LSTSpectra`, ``sky_model`` and ``fg_priors`` those of bin 0.

    Raises
    ------
    ConfigError
        For ``noise.model = "fit"`` or a profiled (maxsmooth) foreground.
    """
    from eorinfer.inference.joint_lst import JointLSTLikelihood, lst_name

    if cfg.noise.model == "fit":
        raise ConfigError("likelihood.lst_bins", cfg.likelihood.lst_bins, "0 with "
                          "noise.model = 'fit' (a fitted noise level per LST bin is not "
                          "supported)")
    parts = [_spectrum_problem(cfg, data.bin(k)) for k in range(data.n_bins)]
    if getattr(parts[0].likelihood, "profile", False):
        raise ConfigError("likelihood.lst_bins", cfg.likelihood.lst_bins, "0 with "
                          "foreground.model = 'maxsmooth' (profiled per bin: not supported)")
    sky = parts[0].sky_model
    like = JointLSTLikelihood([p.likelihood for p in parts], shared=sky.signal_names,
                              lst_hours=data.lst_hours)
    if data.n_bins == 1:
        priors, resolved = parts[0].priors, parts[0].resolved_priors
    else:
        fg_names = sky.foreground.param_names
        named = dict(parts[0].priors.priors)
        resolved = dict(parts[0].resolved_priors)
        for k, p in enumerate(parts):
            for n in fg_names:
                resolved[lst_name(n, k)] = p.resolved_priors[n]
                if n in p.priors.priors:
                    named[lst_name(n, k)] = p.priors.priors[n]
        for n in fg_names:
            named.pop(n, None)
            resolved.pop(n, None)
        priors = PriorSet(like.param_names, named)
    return Problem(likelihood=like, priors=priors, sky_model=sky, data=data,  # type: ignore[arg-type]
                   marginalised=parts[0].marginalised, fg_priors=parts[0].fg_priors,
                   resolved_priors=resolved)
