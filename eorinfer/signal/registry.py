"""One place that maps model names to :class:`~eorinfer.signal.base.SignalModel` instances.

The built-in models register themselves in :data:`eorinfer.utils.registry.signals` here, with
the same ``register`` call a plug-in can use; a plug-in named by import path or entry point is
checked against :func:`check_signal_contract` when first looked up.

>>> model = get_signal_model("gaussian")
>>> model.param_names
('A', 'nu0', 'sigma', 'b')
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.signal.base import ParamSpec, SignalModel
from eorinfer.utils.registry import signals

if TYPE_CHECKING:  # importing eorinfer.config loads every section (~0.1 s): annotation only
    from eorinfer.config.models import SignalConfig

SIGNAL_MODELS = ("physical", "tanh", "gaussian", "flattened_gaussian", "none")
"""Names of the built-in models (:data:`eorinfer.utils.registry.signals` lists plug-ins too)."""

CONVENTIONS = ("ares", "consistent")
"""Conventions of the physical model (``ares`` reproduces ARES's choices)."""

for _name, _path in zip(SIGNAL_MODELS, ("eorinfer.signal.physical:PhysicalModel",
                                        "eorinfer.signal.tanh:TanhModel",
                                        "eorinfer.signal.gaussian:GaussianModel",
                                        "eorinfer.signal.flattened:FlattenedGaussianModel",
                                        "eorinfer.signal.null:NullModel"), strict=True):
    signals.register(_name, _path, builtin=True)

PROBE_FREQ_MHZ = np.linspace(50.0, 100.0, 6)
"""Frequencies (MHz) of the probe call that checks a plug-in model's contract."""


def check_signal_contract(obj: Any, key: str, name: str) -> None:
    """Raise :class:`ConfigError` unless ``obj`` is a working :class:`SignalModel` class.

    The class must subclass :class:`SignalModel`, build without arguments, declare its
    parameters, implement :meth:`~SignalModel.dtb`, and return one finite value per channel
    for its default parameters on :data:`PROBE_FREQ_MHZ`.
    """
    what = "a subclass of eorinfer.signal.SignalModel"
    if not (isinstance(obj, type) and issubclass(obj, SignalModel)):
        raise ConfigError(key, name, f"{what} (got {type(obj).__name__} {obj!r})")
    if all(getattr(obj, m) is getattr(SignalModel, m) for m in ("dtb", "dtb_batch", "_dtb")):
        raise ConfigError(key, name, f"{what} with a method dtb(freq_mhz, theta) (missing)")
    try:
        model = obj()
    except Exception as exc:  # noqa: BLE001 - the plug-in's failure is reported
        raise ConfigError(key, name, f"{what} that builds without arguments "
                          f"({type(exc).__name__}: {exc})") from exc
    if not all(isinstance(p, ParamSpec) for p in model.params):
        raise ConfigError(key, name, f"{what} whose params are ParamSpec entries")
    theta = np.array([p.default for p in model.params], dtype=float)
    try:
        out = np.asarray(model.dtb(PROBE_FREQ_MHZ, theta), dtype=float)
    except Exception as exc:  # noqa: BLE001
        raise ConfigError(key, name, f"{what} whose dtb(freq_mhz, theta) runs at its defaults "
                          f"({type(exc).__name__}: {exc})") from exc
    n = PROBE_FREQ_MHZ.size
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        got = f"shape {out.shape}" if out.shape != (n,) else "non-finite values"
        raise ConfigError(key, name, f"{what} whose dtb(freq_mhz, theta) returns {n} finite "
                          f"values for {n} channels, shape ({n},) (got {got})")


signals.set_contract(check_signal_contract)


def _physical(convention: str, **kwargs: Any) -> SignalModel:
    from eorinfer.signal.physical import PhysicalModel

    return PhysicalModel(convention=convention, **kwargs)


def get_signal_model(name: str, *, convention: str = "ares", **kwargs: Any) -> SignalModel:
    """The signal model called ``name``.

    Parameters
    ----------
    name : str
        One of ``physical``, ``tanh``, ``gaussian``, ``flattened_gaussian``, ``none``, a name
        registered in :data:`eorinfer.utils.registry.signals` (e.g. by an installed
        distribution's ``eorinfer.signal_models`` entry point), or an import path
        ``"package.module:Name"`` of a :class:`SignalModel` subclass.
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
        For an unknown model or convention name, a plug-in that breaks the contract, or
        options the model does not take.
    """
    cls = signals.load(name)
    if convention not in CONVENTIONS:
        raise ConfigError("signal.convention", convention, "one of " + ", ".join(CONVENTIONS))
    if name == "physical":
        return _physical(convention, **kwargs)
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
