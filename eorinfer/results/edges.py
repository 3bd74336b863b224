"""Posterior mass piled up at a prior edge: eorinfer's own diagnostic line.

When the data push a parameter against the edge of its (uniform or log-uniform) prior, the
posterior is cut by the prior rather than shaped by the data: its mean and interval then say
more about the prior than about the sky. Corner plots notice this only as "too few points to
create valid contours"; this module says it plainly.

The test: the posterior mass in the outer ``band`` (default 5 %) of the prior range at one
edge, measured in the coordinate the prior is flat in (ln x for log-uniform). A posterior as
wide as the prior puts ``band`` there; one piled up at the edge puts several times more.
A parameter is flagged when that mass exceeds ``threshold`` (default 0.25, five times the flat
value).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

BAND = 0.05
THRESHOLD = 0.25


def prior_edges(result: Any, priors: dict[str, Any], *, band: float = BAND,
                threshold: float = THRESHOLD) -> list[dict[str, Any]]:
    """The parameters of one result whose posterior piles up at a prior edge.

    Parameters
    ----------
    result : Result
        Samples and weights (``param_names``, ``samples`` (n, p), ``weights`` (n,)).
    priors : dict of str -> PriorSpec
        ``cfg.priors``; only ``uniform`` and ``loguniform`` priors have edges.
    band : float
        Width of the edge band, fraction of the prior range.
    threshold : float
        Posterior mass in the band above which the parameter is flagged.

    Returns
    -------
    list of dict
        ``param, edge ("lower"/"upper"), value (the edge), mass (in the band), band``.
    """
    samples = np.asarray(result.samples, float)
    w = np.asarray(result.weights, float)
    w = w / np.sum(w)
    out = []
    for j, name in enumerate(result.param_names):
        spec = priors.get(name)
        if spec is None or spec.dist not in ("uniform", "loguniform"):
            continue
        x = samples[:, j]
        lo, hi = float(spec.min), float(spec.max)
        if spec.dist == "loguniform":
            x, lo_t, hi_t = np.log(np.clip(x, 1e-300, None)), np.log(lo), np.log(hi)
        else:
            lo_t, hi_t = lo, hi
        width = hi_t - lo_t
        for edge, value, mask in (("lower", lo, x <= lo_t + band * width),
                                  ("upper", hi, x >= hi_t - band * width)):
            mass = float(np.sum(w[mask]))
            if mass > threshold:
                out.append({"param": name, "edge": edge, "value": value, "mass": mass,
                            "band": band})
    return out


def edge_lines(results: dict[str, Any], priors: Mapping[str, Any]) -> list[str]:
    """One plain line per sampler and parameter piled up at a prior edge.

    Parameters
    ----------
    results : dict of str -> Result
        One entry per sampler.
    priors : mapping of str -> PriorSpec
        The ``[priors]`` section (``cfg.priors``).

    Returns
    -------
    list of str
        E.g. ``"emcee: posterior of zJ piles up at the upper prior edge (26): 41 % of the
        mass in the outer 5 % of the prior; the prior, not the data, bounds it"``.
    """
    lines = []
    for sampler, res in results.items():
        for e in prior_edges(res, priors):
            lines.append(f"{sampler}: posterior of {e['param']} piles up at the {e['edge']} "
                         f"prior edge ({e['value']:g}): {100 * e['mass']:.0f} % of the mass in "
                         f"the outer {100 * e['band']:.0f} % of the prior; the prior, not the "
                         f"data, bounds it (widen priors.{e['param']} or read it as a limit)")
    return lines
