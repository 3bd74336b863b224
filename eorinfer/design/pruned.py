"""The pruned design: prune, then eta_max, then the exact noise of the kept antennas.

:func:`prune_product` is the one place that turns a design product into the pruned product
(``design_pruned.nc``): it keeps the antennas :func:`kept_antennas` chooses
(:func:`eorinfer.design.pruning.prune` on grid layouts), fills ``eta_max`` (the Appendix's
figure, :func:`eta_max_of`) and the exact noise (:func:`design_noise`) of the kept set, and
stamps the product with a key of everything that went in. A product that already carries the
key of the same inputs is returned as it is, so ``eorinfer run`` prunes once: the design
stage prunes while designing, and the prune stage finds the stamp. The design driver, and
through :func:`eorinfer.pipeline.assemble_design.prune_design` (which resolves the
configuration) the pipeline's prune stage and ``eorinfer prune``, all call it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config.core import to_dict
from eorinfer.design.exact_noise import exact_noise_for, receiver_temperature, sky_covariance_for
from eorinfer.design.noise import eta_max, eta_max_positions
from eorinfer.design.pruning import PruneResult, prune
from eorinfer.design.sky_covariance import ExactNoiseInputs
from eorinfer.products.design import DesignProduct
from eorinfer.utils.provenance import array_digest, config_hash

if TYPE_CHECKING:
    from eorinfer.config.design import PruneConfig

#: label of the strategy when nothing is pruned because the layout has no grid
ARBITRARY = "none (arbitrary layout)"


@dataclass(frozen=True)
class PruneSpec:
    """How to prune: the ``[prune]`` settings, or the flags of ``eorinfer prune``.

    Attributes
    ----------
    strategy : str
        ``none``, ``greedy``, ``search`` or ``budget``.
    order : str
        Greedy removal order.
    budget : int or None
        Antennas to keep (``budget`` only).
    seed : int
        Seed of the randomised strategies.
    search_kwargs : dict or None
        Passed on to :func:`eorinfer.design.pruning.search_prune`.
    """

    strategy: str = "search"
    order: str = "paper"
    budget: int | None = None
    seed: int = 0
    search_kwargs: dict[str, Any] | None = None

    @classmethod
    def from_config(cls, pc: PruneConfig) -> PruneSpec:
        """The spec of a ``[prune]`` section (search settings left at their defaults)."""
        return cls(pc.strategy, pc.order, pc.budget, pc.seed)


@dataclass(frozen=True)
class PruneOutcome:
    """The kept antennas and how they were chosen.

    Attributes
    ----------
    kept : ndarray of bool, shape (n_ant,)
    strategy : str
        The strategy, ``none``, or :data:`ARBITRARY`.
    result : PruneResult or None
        None when nothing was pruned.
    """

    kept: np.ndarray
    strategy: str
    result: PruneResult | None = None

    def info(self) -> dict[str, Any]:
        """The ``settings["prune"]`` record of the product."""
        out: dict[str, Any] = {"strategy": self.strategy, "n_kept": int(self.kept.sum())}
        if self.result is not None:
            out["n_baselines"] = int(self.result.n_baselines)
        return out


@dataclass(frozen=True)
class PrunedDesign:
    """A pruned design product and how it was made.

    Attributes
    ----------
    product : DesignProduct
        ``kept``, ``eta_max`` and the exact-noise curves of the kept set filled in.
    outcome : PruneOutcome or None
        None when the product came in pruned already (``reused``).
    reused : bool
        True when the product already carried the key of these inputs.
    """

    product: DesignProduct
    outcome: PruneOutcome | None = None
    reused: bool = False

    @property
    def strategy(self) -> str:
        """The strategy that chose the kept antennas."""
        if self.outcome is not None:
            return self.outcome.strategy
        return str(self.product.settings.get("prune", {}).get("strategy", ""))


def kept_antennas(p: np.ndarray | None, q: np.ndarray | None, spec: PruneSpec,
                  weights: FloatArray | None = None, n_ant: int | None = None) -> PruneOutcome:
    """The antennas to keep: every one for arbitrary layouts or ``none``, else :func:`prune`.

    Parameters
    ----------
    p, q : ndarray of int, shape (n_ant,), or None
        Grid indices (None for arbitrary layouts; then ``weights`` gives n_ant).
    spec : PruneSpec
    weights : ndarray, shape (n_freq, n_ant), optional
        Weights for eta_max (``budget`` minimises its worst channel).
    n_ant : int, optional
        Number of antennas of an arbitrary layout (default: from ``weights``).
    """
    if p is None or q is None:
        n = n_ant if n_ant is not None else int(np.shape(weights)[-1])
        return PruneOutcome(np.ones(n, bool), ARBITRARY)
    if spec.strategy == "none":
        return PruneOutcome(np.ones(len(p), bool), "none")
    res = prune(p, q, spec.strategy, order=spec.order, budget=spec.budget, weights=weights,
                seed=spec.seed, search_kwargs=spec.search_kwargs)
    return PruneOutcome(np.asarray(res.kept, bool), res.strategy, res)


def eta_max_of(layout: Any, weights: FloatArray, kept: np.ndarray) -> FloatArray:
    """eta_max(freq) of the kept set, shape (n_freq,) (grid form, or from positions).

    Parameters
    ----------
    layout : Layout or DesignProduct
        ``p``, ``q`` (None for arbitrary layouts), ``x_m``, ``y_m``.
    weights : ndarray, shape (n_freq, n_ant)
    kept : ndarray of bool, shape (n_ant,)
    """
    if layout.p is not None:
        eta = eta_max(layout.p, layout.q, weights, kept)
    else:
        eta = eta_max_positions(layout.x_m, layout.y_m, weights, kept)
    return np.atleast_1d(np.asarray(eta, float))


def design_noise(inputs: ExactNoiseInputs, layout: Any, weights: FloatArray, kept: np.ndarray,
                 freq_mhz: FloatArray, element: Beam | None = None,
                 sky_cov: FloatArray | None = None) -> dict[str, FloatArray]:
    """Exact noise of a design: sky efficiency, noise factors of both paradigms, T_ant.

    The sky covariance is computed once, here, unless given: with ``inputs.noise_lst_bins``
    = n > 0 it is n per-LST covariances and the variance is their day mean (the exact 24 h
    figure); else the 24 h mean-sky covariance (``sky_cov`` when the caller has it).

    Parameters
    ----------
    inputs : ExactNoiseInputs
        Sky, site, default element, ``nside``, ``noise_lst_bins`` and the receiver
        temperature (``inputs.noise.receiver_temperature_k``, K).
    layout : Layout or DesignProduct
    weights : ndarray, shape (n_freq, n_ant)
    kept : ndarray of bool, shape (n_ant,)
    freq_mhz : ndarray, shape (n_freq,)
    element : Beam, optional
        Element pattern (default ``inputs.element()``).
    sky_cov : ndarray, optional
        The 24 h mean-sky covariance of :func:`~eorinfer.design.exact_noise.sky_covariance_for`
        (used only when ``inputs.noise_lst_bins`` is 0).

    Returns
    -------
    dict
        ``sky_efficiency``, ``noise_factor`` (correlation paradigm of the kept antennas),
        ``noise_factor_dbf`` (full DBF array), ``t_ant_k``, ``receiver_temperature_k``,
        each of shape (n_freq,).
    """
    n_lst = int(inputs.noise_lst_bins)
    if n_lst > 0:
        sky_cov = sky_covariance_for(inputs, layout, freq_mhz, element, n_lst=n_lst)
    elif sky_cov is None:
        sky_cov = sky_covariance_for(inputs, layout, freq_mhz, element)
    t_rcv = receiver_temperature(inputs.noise.receiver_temperature_k, freq_mhz)
    corr = exact_noise_for(layout, weights, kept, sky_cov, t_rcv, "correlation")
    dbf = exact_noise_for(layout, weights, kept, sky_cov, t_rcv, "dbf")
    return {"sky_efficiency": corr.sky_efficiency, "noise_factor": corr.noise_factor,
            "noise_factor_dbf": dbf.noise_factor, "t_ant_k": corr.t_ant_k,
            "receiver_temperature_k": t_rcv}


def pattern_error_record(inputs: ExactNoiseInputs, product: DesignProduct, kept: np.ndarray,
                         element: Beam | None = None) -> dict[str, Any]:
    """The error the pruning makes when equal baselines do not have equal patterns.

    With one pattern for every antenna the correlation paradigm's beam is the full array's
    (``worst`` = 0, exact); with a complex field per antenna (``beam.element = "embedded"``,
    ``embedded_k > 1``) it is :func:`eorinfer.design.antenna_fields.pruning_pattern_error`
    per channel on the ``inputs.nside`` upper hemisphere.

    Parameters
    ----------
    inputs : ExactNoiseInputs
        ``nside`` and the default element (``inputs.element()``).
    product : DesignProduct
        Positions, real weights (n_freq, n_ant) and channels.
    kept : ndarray of bool, shape (n_ant,)
    element : Beam, optional
        The element (default: the configured one, built only if it is the embedded LPDA).

    Returns
    -------
    dict
        ``worst`` (float, dimensionless), ``rms_relative`` (list per channel, or None),
        ``definition`` and ``text``.
    """
    from eorinfer.design.antenna_fields import (
        PRUNE_ERROR_DEFINITION,
        channel_fields,
        has_antenna_fields,
        pruning_pattern_error,
    )

    if element is None and inputs.beam.element == "embedded" and inputs.beam.embedded_k > 1:
        element = inputs.element()
    if not has_antenna_fields(element):
        return {"worst": 0.0, "rms_relative": None, "definition": PRUNE_ERROR_DEFINITION,
                "text": "one pattern for every antenna: equal baselines see equal patterns, "
                        "the pruned beam is the full array's (error 0)"}
    from eorinfer.design.objective import full_pixels
    from eorinfer.geometry import hemisphere

    hemi = hemisphere(inputs.nside)
    pix = full_pixels(hemi.n, hemi.domega_sr)
    w = np.real(np.asarray(product.weights))
    eps = np.array([pruning_pattern_error(
        product.x_m, product.y_m, w[i:i + 1], kept,
        channel_fields(element, product.x_m, product.y_m, [f], pix.n), pix)[0]
        for i, f in enumerate(product.freq_mhz)])
    worst = int(np.argmax(eps))
    return {"worst": float(eps[worst]), "rms_relative": eps.tolist(),
            "definition": PRUNE_ERROR_DEFINITION,
            "text": f"a field per antenna: the pruned (correlation) beam differs from the full "
                    f"array's by {eps[worst]:.3g} rms relative at {product.freq_mhz[worst]:g} "
                    f"MHz (worst channel; median {np.median(eps):.3g})"}


def prune_key(inputs: ExactNoiseInputs, product: DesignProduct, spec: PruneSpec,
              custom_element: bool = False) -> str:
    """Hash of every input of :func:`prune_product`: the design's arrays and the settings."""
    body = {"spec": {"strategy": spec.strategy, "order": spec.order, "budget": spec.budget,
                     "seed": spec.seed, "search": spec.search_kwargs},
            "product": array_digest(product.freq_mhz, product.weights, product.x_m, product.y_m,
                               product.p, product.q),
            "noise": to_dict(inputs.noise), "nside": inputs.nside,
            "noise_lst_bins": inputs.noise_lst_bins, "sky": to_dict(inputs.sky),
            "site": to_dict(inputs.site), "beam": to_dict(inputs.beam), "custom": custom_element}
    return config_hash(body)


def prune_product(inputs: ExactNoiseInputs, product: DesignProduct, spec: PruneSpec,
                  *, outcome: PruneOutcome | None = None, element: Beam | None = None,
                  sky_cov: FloatArray | None = None, custom_element: bool | None = None,
                  reuse: bool = True) -> PrunedDesign:
    """Prune a design, then fill eta_max and the exact noise of the kept antennas.

    Parameters
    ----------
    inputs : ExactNoiseInputs
        The sky, site, default element, ``nside``, ``noise_lst_bins`` and receiver
        temperature of the exact noise.
    product : DesignProduct
        The design (its ``kept`` and noise curves are replaced).
    spec : PruneSpec
        How to prune (e.g. ``PruneSpec.from_config(cfg.prune)``).
    outcome : PruneOutcome, optional
        Antennas chosen already (e.g. before the weights were optimised); not pruned again.
    element : Beam, optional
        Element pattern of the exact noise (default ``inputs.element()``).
    sky_cov : ndarray, optional
        The 24 h mean-sky covariance, when the caller has it (:func:`design_noise`).
    custom_element : bool, optional
        Whether ``element`` differs from the default (default: whether it is given); a
        product made with a custom element is never reused for the configured one.
    reuse : bool
        Return ``product`` unchanged when it carries the key of these inputs.

    Returns
    -------
    PrunedDesign
    """
    custom = element is not None if custom_element is None else custom_element
    key = prune_key(inputs, product, spec, custom_element=custom)
    if reuse and outcome is None and product.settings.get("pruned_with") == key:
        return PrunedDesign(product, None, reused=True)
    if outcome is None:
        outcome = kept_antennas(product.p, product.q, spec, product.weights)
    kept = outcome.kept
    noise = design_noise(inputs, product, product.weights, kept, product.freq_mhz, element,
                         sky_cov)
    info = {**outcome.info(), "pattern_error": pattern_error_record(inputs, product, kept,
                                                                    element)}
    settings = {**product.settings, "prune": info, "pruned_with": key}
    pruned = product.replace(kept=kept, eta_max=eta_max_of(product, product.weights, kept),
                             settings=settings, **noise)
    return PrunedDesign(pruned, outcome)
