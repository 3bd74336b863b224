"""The problem a sampler runs: data, signal, foreground, noise, priors and their likelihood.

:class:`Problem` is built from objects (:meth:`Problem.from_objects`: a spectrum, a foreground
basis, a signal model and priors); the configuration's problem is assembled at the pipeline
layer (:func:`eorinfer.pipeline.problem.build_problem`, ``eorinfer.Problem.from_config``).
:func:`smooth_foreground_priors` gives the data-independent foreground priors (the table in
:mod:`eorinfer.pipeline.problem`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Normal, Prior, PriorSet
from eorinfer.products.observed import ObservedSpectrum


@dataclass(frozen=True)
class Problem:
    """Everything a sampler run needs: data, signal, foreground, noise, priors and likelihood.

    Build one from objects with :meth:`from_objects` (or, through the public
    ``eorinfer.Problem``, from a configuration with ``from_config``), and run a sampler on it
    with :func:`eorinfer.sample`.

    Attributes
    ----------
    likelihood : GaussianLikelihood or MarginalLikelihood
    priors : PriorSet
        On ``likelihood.param_names``.
    sky_model : SkyModel
        Foreground + signal on the data grid.
    data : ObservedSpectrum
    marginalised : bool
        True when the foreground coefficients are integrated out.
    fg_priors : tuple of Prior
        Priors of a0..an (used by the marginal likelihood and for plots).
    resolved_priors : dict
        Every prior as plain numbers (provenance).
    """

    likelihood: Any
    priors: PriorSet
    sky_model: SkyModel
    data: ObservedSpectrum
    marginalised: bool
    fg_priors: tuple[Prior, ...]
    resolved_priors: dict[str, dict[str, Any]]

    @property
    def param_names(self) -> tuple[str, ...]:
        """The parameters the samplers explore (the free ones, fixed priors left out)."""
        return tuple(self.priors.free_names)

    def fingerprint(self) -> dict[str, Any]:
        """What identifies this problem in a run folder (resume checks, provenance).

        Returns
        -------
        dict
            ``data_digest`` (frequencies, temperatures, sigma and channel weights of the
            spectrum), ``likelihood`` (its class), ``foreground`` (family and degree),
            ``signal`` (the model's class and parameters), ``param_names``, ``marginalised``
            and ``resolved_priors``: plain values, equal for equal problems.
        """
        from eorinfer.utils.provenance import array_digest

        d = self.data
        fg = self.sky_model.foreground
        sig = self.sky_model.signal
        return {
            "data_digest": array_digest(d.freq_mhz, d.t_k, d.sigma_k, d.weights),
            "likelihood": type(self.likelihood).__qualname__,
            "foreground": [str(getattr(fg, "family", type(fg).__name__)),
                           int(getattr(fg, "degree", -1)),
                           float(getattr(fg, "ref_freq_mhz", 0.0)),
                           float(getattr(fg, "beta", 0.0))],
            "signal": ("none" if sig is None else
                       f"{type(sig).__module__}:{type(sig).__qualname__}"),
            "param_names": list(self.param_names),
            "marginalised": bool(self.marginalised),
            "resolved_priors": self.resolved_priors,
        }

    @classmethod
    def from_objects(cls, data: ObservedSpectrum, foreground: ForegroundBasis,
                     signal: Any = None, *, priors: Mapping[str, Prior],
                     foreground_priors: Sequence[Prior] | None = None,
                     sigma_k: FloatArray | None = None, marginalise: bool = True) -> Problem:
        """A problem from objects: a spectrum, a foreground basis, a signal model, priors.

        Parameters
        ----------
        data : ObservedSpectrum
            ``freq_mhz`` (MHz), ``t_k`` (K) and, unless ``sigma_k`` is given, ``sigma_k`` (K).
        foreground : ForegroundBasis
            The family on ``data.freq_mhz``, e.g. ``ForegroundBasis(freq, "linlog", 5)`` (a
            plug-in family by its name or ``"package.module:Name"``).
        signal : SignalModel, optional
            The 21 cm model (built-in or plug-in); None fits the foreground alone.
        priors : mapping of str -> Prior
            A prior for every signal parameter (``Fixed`` holds one); without
            ``marginalise``, also for the coefficients not in ``foreground_priors``.
        foreground_priors : sequence of Prior, optional
            Priors of a0..an (default: the data-independent ``smooth_foreground`` ones,
            :func:`smooth_foreground_priors`). Normal priors are integrated out exactly when
            the family is linear.
        sigma_k : ndarray, shape (n_freq,), optional
            Noise sd per channel in K (default ``data.sigma_k``).
        marginalise : bool
            Integrate the foreground coefficients out (the samplers then explore only the
            signal parameters).

        Returns
        -------
        Problem
        """
        sky = SkyModel(data.freq_mhz, foreground, signal)
        fg_pri = (list(foreground_priors) if foreground_priors is not None
                  else smooth_foreground_priors(foreground))
        if len(fg_pri) != len(foreground.param_names):
            raise ConfigError("foreground_priors", len(fg_pri),
                              f"{len(foreground.param_names)} priors (a0..a{foreground.degree})")
        sig_pri = {n: priors[n] for n in sky.signal_names if n in priors}
        missing = [n for n in sky.signal_names if n not in sig_pri]
        if missing:
            raise ConfigError(f"priors.{missing[0]}", None, "a prior for every 21 cm "
                              f"parameter: {', '.join(sky.signal_names)}")
        sigma = np.asarray(data.sigma_k if sigma_k is None else sigma_k, float)
        named_fg = dict(zip(foreground.param_names, fg_pri, strict=True))
        like: Any
        if getattr(foreground.model, "profile", False):  # maxsmooth: profiled, always
            from eorinfer.foreground.maxsmooth import MaxSmoothProfileLikelihood

            like = MaxSmoothProfileLikelihood(data.t_k, sky, sigma)
            prior_set = PriorSet(like.param_names, sig_pri)
            marginalise = True
        elif marginalise:
            like = MarginalLikelihood(data.t_k, sky, sigma, fg_pri)
            prior_set = PriorSet(like.param_names, sig_pri)
        else:
            like = GaussianLikelihood(data.freq_mhz, data.t_k, sky, sigma_k=sigma)
            prior_set = PriorSet(sky.param_names, {**sig_pri, **named_fg,
                                                   **{k: v for k, v in priors.items()
                                                      if k in named_fg}})
        resolved = PriorSet(sky.param_names, {**sig_pri, **named_fg}).describe()
        return cls(likelihood=like, priors=prior_set, sky_model=sky, data=data,
                   marginalised=bool(marginalise), fg_priors=tuple(fg_pri),
                   resolved_priors=resolved)


def smooth_foreground_priors(fg: ForegroundBasis, width: float = 1.0,
                             t_ref_k: float = 3000.0) -> list[Prior]:
    """The data-independent foreground priors of the module docstring's table.

    Parameters
    ----------
    fg : ForegroundBasis
        Family, degree, reference frequency and frequency grid.
    width : float
        W: every sd is multiplied by it.
    t_ref_k : float
        Typical sky temperature at ``fg.ref_freq_mhz`` (K), the centre of a0.

    Returns
    -------
    list of Normal
        One per coefficient a0..an.
    """
    x_max = float(np.max(np.abs(np.log(fg.freq_mhz / fg.ref_freq_mhz))))
    x_max = max(x_max, 1e-3)
    out: list[Prior] = []
    for i in range(fg.degree + 1):
        if not fg.is_linear:  # logpoly, or a log-linear plug-in family
            mean, sd = ((np.log(t_ref_k), 2.0) if i == 0 else (-2.5, 0.5) if i == 1
                        else (0.0, 0.1 / x_max**i))
        else:
            mean, sd = ((t_ref_k, t_ref_k) if i == 0 else (0.0, 0.5 * t_ref_k) if i == 1
                        else (0.0, 0.1 * t_ref_k / x_max**i))
        out.append(Normal(float(mean), float(sd * width)))
    return out


