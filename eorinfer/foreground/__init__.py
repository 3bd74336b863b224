"""Foreground models: log-space polynomial and linear-in-coefficient families."""

from eorinfer.foreground.base import Foreground, ForegroundFit
from eorinfer.foreground.edges import EdgesPhysicalForeground, EdgesPolyForeground
from eorinfer.foreground.factory import FOREGROUND_MODELS, make_foreground
from eorinfer.foreground.linlog import LinLogForeground
from eorinfer.foreground.logpoly import (
    LogPolyFit,
    LogPolyForeground,
    fit_logpoly,
    logpoly_design_matrix,
)

__all__ = [
    "EdgesPhysicalForeground",
    "EdgesPolyForeground",
    "FOREGROUND_MODELS",
    "Foreground",
    "ForegroundFit",
    "LinLogForeground",
    "LogPolyFit",
    "LogPolyForeground",
    "fit_logpoly",
    "logpoly_design_matrix",
    "make_foreground",
]
