"""Inference: data, likelihoods, priors and posterior draws of the signal.

A configuration's problem is assembled one layer up (:mod:`eorinfer.pipeline.problem`:
``build_problem``; :mod:`eorinfer.pipeline.observed_data`: ``mock_data``,
``read_spectrum_data``), and the fit driver that runs the samplers on it lives there too, in
:mod:`eorinfer.pipeline.fit`:

>>> from eorinfer.config import load_config
>>> from eorinfer.pipeline.fit import fit                   # doctest: +SKIP
>>> results = fit(load_config("models/paper_example.toml"), sampler="both")  # doctest: +SKIP
"""

from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.inference.build import Problem
from eorinfer.inference.draws import posterior_signal_draws
from eorinfer.inference.likelihood import (
    GaussianLikelihood,
    LinearGaussianLikelihood,
    ZeroLikelihood,
)
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Fixed, LogUniform, Normal, PriorSet, Uniform
from eorinfer.products.observed import ObservedSpectrum

__all__ = [
    "Fixed", "ForegroundBasis", "GaussianLikelihood", "LinearGaussianLikelihood", "LogUniform",
    "MarginalLikelihood", "Normal", "ObservedSpectrum", "PriorSet", "Problem", "SkyModel",
    "Uniform", "ZeroLikelihood", "linear_gaussian_posterior", "posterior_signal_draws",
]

# measured spectra and the fitted noise level (docs/measured.md)
from eorinfer.inference.noisefit import (  # noqa: E402
    FittedNoiseLikelihood,
    NoiseMarginalLikelihood,
)
from eorinfer.inference.textspec import read_text_spectrum  # noqa: E402

__all__ += ["FittedNoiseLikelihood", "NoiseMarginalLikelihood", "read_text_spectrum"]

