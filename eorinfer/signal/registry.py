"""One place that maps model names to :class:`~eorinfer.signal.base.SignalModel` instances.

>>> model = get_signal_model("gaussian")
>>> model.param_names
('A', 'nu0', 'sigma', 'b')
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.signal.base import SignalModel

if TYPE_CHECKING:  # importing eorinfer.config loads every section (~0.1 s): annotation only
    from eorinfer.config.models import SignalConfig

SIGNAL_MODELS = ("physical", "tanh", "gaussian", "flattened_gaussian", "none")
"""Names accepted by :func:`get_signal_model`."""

CONVENTIONS = ("ares", "consistent")
"""Conventions of the physical model (``ares`` reproduces ARES's choices)."""


def _physical(convention: str, **kwargs: Any) -> SignalModel:
    from eorinfer.signal.physical import PhysicalModel

    return PhysicalModel(convention=convention, **kwargs)


def get_signal_model(name: str, *, convention: str = "ares", **kwargs: Any) -> SignalModel:
    """The signal model called ``name``.

    Parameters
    ----------
    name : str
        One of ``physical``, ``tanh``, ``gaussian``, ``flattened_gaussian``, ``none``.
    convention : str
        ``ares`` or ``consistent`` (used by the physical model; checked for all).
    **kwargs
        Passed to the model's constructor (e.g. ``nuisance=True`` for ``tanh``).

    Returns
    -------
    SignalModel

    Raises
    ------
    ConfigError
        For an unknown model or convention name, or options the model does not take.
    """
    if name not in SIGNAL_MODELS:
        raise ConfigError("signal.model", name, "one of " + ", ".join(SIGNAL_MODELS))
    if convention not in CONVENTIONS:
        raise ConfigError("signal.convention", convention, "one of " + ", ".join(CONVENTIONS))
    if name == "physical":
        return _physical(convention, **kwargs)
    if name == "tanh":
        from eorinfer.signal.tanh import TanhModel as cls
    elif name == "gaussian":
        from eorinfer.signal.gaussian import GaussianModel as cls
    elif name == "flattened_gaussian":
        from eorinfer.signal.flattened import FlattenedGaussianModel as cls
    else:
        from eorinfer.signal.null import NullModel as cls
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"signal.{name}", sorted(kwargs),
                          f"options accepted by the {name!r} model ({exc})") from exc


def signal_from_config(cfg: SignalConfig) -> tuple[SignalModel, FloatArray]:
    """The model and parameter vector a ``[signal]`` section describes.

    Parameters
    ----------
    cfg : SignalConfig
        ``model``, ``convention``, ``params`` (name -> value; unset names take the model's
        defaults), ``nuisance`` (tanh only), ``parameterisation`` and ``hmf_model``
        (physical only).

    Returns
    -------
    model : SignalModel
    theta : ndarray, shape (n_param,)

    Raises
    ------
    ConfigError
        For unknown names, unknown parameters or values outside their physical domain
        (the field is ``signal.params.<name>``).
    """
    kwargs: dict[str, Any] = {"nuisance": True} if cfg.model == "tanh" and cfg.nuisance else {}
    if cfg.nuisance and cfg.model != "tanh":
        raise ConfigError("signal.nuisance", True, "false unless signal.model = 'tanh'")
    physical_opts = {"parameterisation": (cfg.parameterisation, "direct"),
                     "hmf_model": (cfg.hmf_model, "ST")}
    for key, (value, default) in physical_opts.items():
        if cfg.model == "physical":
            kwargs[key] = value
        elif value != default:
            raise ConfigError(f"signal.{key}", value,
                              f"{default!r} unless signal.model = 'physical'")
    model = get_signal_model(cfg.model, convention=cfg.convention, **kwargs)
    return model, model.theta_from(cfg.params, field_prefix="signal.params")
