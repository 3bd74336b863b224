"""Analysis configuration: TOML files in ``models/`` loaded into typed, validated objects.

>>> cfg = load_config(None, ["sky.spectral_index=-2.6"])
>>> cfg.sky.spectral_index
-2.6

Every section is a frozen dataclass (see the modules of this package); unknown keys and bad
values raise :class:`~eorinfer.errors.ConfigError` naming the key, the value and what is
allowed. :func:`write_config_complete` stores the resolved configuration next to every output.

A TOML file means "the quick-start analysis plus these keys"
(:mod:`eorinfer.config.quickstart`): :func:`load_config` merges the file onto the quick start,
and the defaults of the configuration classes (the library defaults) fill in only what neither
sets. That is exactly what ``eorinfer config FILE`` prints and what every command runs.
:func:`config_from_dict` starts from the library defaults unless told otherwise (a
``config_complete.toml`` is already complete).
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tomli_w

from eorinfer.config.core import apply_overrides, build_section, setting, to_dict
from eorinfer.config.data import DataConfig
from eorinfer.config.design import ArrayConfig, DesignConfig, PruneConfig
from eorinfer.config.inference import (
    LikelihoodConfig,
    NoiseConfig,
    PriorSpec,
    SamplerConfig,
)
from eorinfer.config.models import ForegroundConfig, SignalConfig
from eorinfer.config.pipeline import CompareConfig, RunConfig, SbcConfig, ToleranceConfig
from eorinfer.config.quickstart import QUICK_START, merge_onto_quick_start, quick_start_dict
from eorinfer.config.removed import refuse_removed, refuse_removed_overrides
from eorinfer.config.simulate import (
    BeamConfig,
    FreqsConfig,
    ObservationConfig,
    SiteConfig,
    SkyConfig,
)
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.io import atomic_write_text
from eorinfer.utils.provenance import config_hash, provenance

__all__ = [
    "AnalysisConfig",
    "load_config",
    "config_from_dict",
    "write_config_complete",
    "read_config_complete",
    "config_to_dict",
    "setting",
    "QUICK_START",
    "quick_start_dict",
    "merge_onto_quick_start",
]


@dataclass(frozen=True)
class AnalysisConfig:
    """A whole analysis: every section, with defaults for the ones a file leaves out."""

    name: str = setting("default", doc="run label (output folder name under chains/)")
    freqs: FreqsConfig = setting(default_factory=FreqsConfig)
    sky: SkyConfig = setting(default_factory=SkyConfig)
    site: SiteConfig = setting(default_factory=SiteConfig)
    beam: BeamConfig = setting(default_factory=BeamConfig)
    observation: ObservationConfig = setting(default_factory=ObservationConfig)
    array: ArrayConfig = setting(default_factory=ArrayConfig)
    design: DesignConfig = setting(default_factory=DesignConfig)
    prune: PruneConfig = setting(default_factory=PruneConfig)
    signal: SignalConfig = setting(default_factory=SignalConfig)
    foreground: ForegroundConfig = setting(default_factory=ForegroundConfig)
    noise: NoiseConfig = setting(default_factory=NoiseConfig)
    likelihood: LikelihoodConfig = setting(default_factory=LikelihoodConfig)
    priors: dict[str, PriorSpec] = setting(
        default_factory=dict, doc="one prior per parameter, [priors.<name>] (keys below); "
        "[priors.foreground] for the foreground coefficients as a group")
    sampler: SamplerConfig = setting(default_factory=SamplerConfig)
    run: RunConfig = setting(default_factory=RunConfig)
    tolerance: ToleranceConfig = setting(default_factory=ToleranceConfig)
    sbc: SbcConfig = setting(default_factory=SbcConfig)
    compare: CompareConfig = setting(default_factory=CompareConfig)
    data: DataConfig = setting(default_factory=DataConfig)
    source: str | None = setting(None, doc="path of the TOML file this came from")

    def check(self, prefix: str) -> None:
        """The run name is one plain folder name (it becomes ``chains/<name>``)."""
        from eorinfer.utils.outdir import check_run_name

        check_run_name(self.name, f"{prefix}.name" if prefix else "name")


def config_from_dict(data: dict[str, Any], overrides: list[str] | tuple[str, ...] = (),
                     base_dir: str | os.PathLike[str] | None = None, *,
                     defaults: Literal["library", "quick_start"] = "library") -> AnalysisConfig:
    """Build a validated :class:`AnalysisConfig` from a raw dictionary.

    Parameters
    ----------
    data : dict
        Raw nested configuration (e.g. parsed TOML).
    overrides : sequence of str
        ``section.key=value`` strings applied on top.
    base_dir : path, optional
        Relative file paths in the file are resolved against it (the TOML file's folder).
        Paths given through ``overrides`` are resolved against the working directory.
    defaults : {"library", "quick_start"}
        What ``data`` is laid onto: ``"library"``, the defaults of the configuration classes
        alone (right for a complete configuration, e.g. a ``config_complete.toml``), or
        ``"quick_start"``, the quick-start analysis first
        (:func:`~eorinfer.config.quickstart.merge_onto_quick_start`; what a TOML file means,
        see :func:`load_config`).

    Returns
    -------
    AnalysisConfig

    Raises
    ------
    ConfigError
        On unknown keys or invalid values, and on a key removed in 0.2.0 (naming the key that
        replaced it, :mod:`eorinfer.config.removed`).
    """
    raw = dict(data)
    raw.pop("meta", None)  # provenance block of a config_complete.toml
    if base_dir is not None:
        raw = _resolve_paths(raw, Path(base_dir))
    refuse_removed(raw)
    refuse_removed_overrides(overrides)
    if defaults == "quick_start":
        raw = merge_onto_quick_start(raw)
    elif defaults != "library":
        raise ValueError(f"defaults must be 'library' or 'quick_start', not {defaults!r}")
    return build_section(AnalysisConfig, apply_overrides(raw, list(overrides)))


_PATH_KEYS = {("sky", "map"), ("sky", "index_map"), ("beam", "file"),
              ("beam", "embedded_load_file"),
              ("beam", "cache_dir"), ("array", "positions_file"), ("design", "file"),
              ("design", "target_file"), ("data", "file")}


def _resolve_paths(raw: dict[str, Any], base: Path) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for section, key in _PATH_KEYS:
        value = out.get(section, {}).get(key) if isinstance(out.get(section), dict) else None
        if isinstance(value, str) and value and not os.path.isabs(value):
            out[section][key] = str((base / value).resolve())
    return out


def load_config(path: str | os.PathLike[str] | None = None,
                overrides: list[str] | tuple[str, ...] = ()) -> AnalysisConfig:
    """Load a TOML analysis file: the quick-start analysis plus the file's keys.

    The file is merged onto :data:`~eorinfer.config.quickstart.QUICK_START` (tables key by
    key; a prior given in the file replaces the quick start's prior of that name whole), then
    the overrides are applied and the library defaults of the configuration classes fill in the
    rest. ``[array] size = 5`` alone is therefore the quick start on a 5 x 5 grid, exactly what
    ``eorinfer config FILE`` prints.

    Parameters
    ----------
    path : path or None
        TOML file. None gives the library defaults of the configuration classes alone (no
        quick start; for the quick start itself use
        :func:`eorinfer.pipeline.defaults.load_run_config` or ``default_config``).
    overrides : sequence of str
        ``section.key=value`` overrides.

    Returns
    -------
    AnalysisConfig

    Raises
    ------
    InputError
        If the file is missing or is not valid TOML.
    ConfigError
        On unknown keys or invalid values.
    """
    if path is None:
        return config_from_dict({}, overrides)
    p = Path(path)
    if not p.is_file():
        raise InputError(f"configuration file {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"configuration file {str(p)!r} is not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise InputError(f"configuration file {str(p)!r} is not UTF-8 text (byte "
                         f"{exc.start}: {exc.reason}); is it a TOML file?") from exc
    except OSError as exc:
        raise InputError(f"configuration file {str(p)!r} cannot be read: "
                         f"{exc.strerror or exc}") from exc
    cfg = config_from_dict(data, overrides, base_dir=p.parent, defaults="quick_start")
    return dataclasses.replace(cfg, source=str(p.resolve()))


def config_to_dict(cfg: AnalysisConfig) -> dict[str, Any]:
    """The resolved configuration as a plain nested dictionary."""
    return to_dict(cfg)


def write_config_complete(cfg: AnalysisConfig, outdir: str | os.PathLike[str],
                          extra: dict[str, Any] | None = None) -> Path:
    """Write ``config_complete.toml``: the resolved configuration plus a ``[meta]`` block.

    Parameters
    ----------
    cfg : AnalysisConfig
        Resolved configuration.
    outdir : path
        Output folder (created if needed).
    extra : dict, optional
        More entries for ``[meta]`` (e.g. the command that was run).

    Returns
    -------
    pathlib.Path
        Path of the written file.
    """
    body = config_to_dict(cfg)
    meta = provenance()
    meta["config_hash"] = config_hash(body)
    if extra:
        meta.update(extra)
    body["meta"] = meta
    return atomic_write_text(Path(outdir) / "config_complete.toml", tomli_w.dumps(body))


def read_config_complete(path: str | os.PathLike[str]) -> tuple[AnalysisConfig, dict[str, Any]]:
    """Read a ``config_complete.toml`` back: the configuration and its ``[meta]`` block."""
    p = Path(path)
    if p.is_dir():
        p = p / "config_complete.toml"
    if not p.is_file():
        raise InputError(f"{str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{str(p)!r} is not a readable config_complete.toml ({exc}); use "
                         "--force to start again, or another --out") from exc
    meta = data.pop("meta", {})
    return config_from_dict(data), meta


def check_same_config(cfg: AnalysisConfig, outdir: str | os.PathLike[str]) -> None:
    """Raise if ``outdir`` holds a run made with a different configuration.

    Parameters
    ----------
    cfg : AnalysisConfig
        Configuration of the run about to start.
    outdir : path
        Output folder; nothing is checked if it has no ``config_complete.toml``.
    """
    p = Path(outdir) / "config_complete.toml"
    if not p.is_file():
        return
    _, meta = read_config_complete(p)
    new_hash = config_hash(config_to_dict(cfg))
    if meta.get("config_hash") not in (None, new_hash):
        raise ConfigError(str(p), meta.get("config_hash"),
                          f"the same configuration as this run (hash {new_hash}); use another "
                          "--out folder, or --force to start over")
