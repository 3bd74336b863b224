"""Inference: data, likelihoods, priors and posterior draws of the signal.

The fit driver that runs the samplers on these lives one layer up, in
:mod:`eorinfer.pipeline.fit`:

>>> from eorinfer.config import load_config
>>> from eorinfer.pipeline.fit import fit                   # doctest: +SKIP
>>> results = fit(load_config("models/paper_example.toml"), sampler="both")  # doctest: +SKIP
"""

from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.inference.build import Problem, build_problem
from eorinfer.inference.data import mock_data, read_spectrum_data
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
    "Uniform", "ZeroLikelihood", "build_problem", "linear_gaussian_posterior",
    "mock_data", "posterior_signal_draws", "read_spectrum_data",
]

# measured spectra and the fitted noise level (docs/measured.md)
from eorinfer.inference.measured import load_measured  # noqa: E402
from eorinfer.inference.noisefit import (  # noqa: E402
    FittedNoiseLikelihood,
    NoiseMarginalLikelihood,
)
from eorinfer.inference.textspec import read_text_spectrum  # noqa: E402

__all__ += ["FittedNoiseLikelihood", "NoiseMarginalLikelihood", "load_measured",
            "read_text_spectrum"]

