"""Foreground models: log-space polynomial and linear-in-coefficient families."""

from eorinfer.foreground.logpoly import fit_logpoly, logpoly_design_matrix

__all__ = ["fit_logpoly", "logpoly_design_matrix"]
