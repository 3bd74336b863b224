"""Resume checkpoint of a design run: per-channel solutions in ``design_checkpoint.npz``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config.core import to_dict
from eorinfer.config.design import ArrayConfig, DesignConfig
from eorinfer.config.simulate import BeamConfig, FreqsConfig, SiteConfig, SkyConfig
from eorinfer.utils.io import atomic_write_with
from eorinfer.utils.mpi import mpi_rank
from eorinfer.utils.provenance import config_hash

CHECKPOINT = "design_checkpoint.npz"


class DesignCheckpoint:
    """Per-channel results in ``design_checkpoint.npz``, keyed by the configuration hash."""

    def __init__(self, outdir: str | Path | None, key: str, n_chan: int, n_free: int) -> None:
        self.path = None if outdir is None else Path(outdir) / CHECKPOINT
        self.key = key
        self.theta = np.full((n_chan, n_free), np.nan)
        self.info = np.full((n_chan, 3), np.nan)  # objective, seconds, nfev
        self.stage = "channels"
        if self.path is not None and self.path.is_file():
            with np.load(self.path, allow_pickle=False) as data:
                if str(data["key"]) == key and data["theta"].shape == self.theta.shape:
                    self.theta, self.info = data["theta"], data["info"]
                    self.stage = str(data["stage"])

    @property
    def joint_path(self) -> Path | None:
        """The file of the jointly refined solutions (None without a folder)."""
        return None if self.path is None else Path(str(self.path) + ".joint.npy")

    def done(self, i: int) -> bool:
        """Whether channel ``i`` is solved."""
        return bool(np.all(np.isfinite(self.theta[i])))

    def put(self, i: int, theta: FloatArray, objective: float, seconds: float,
            nfev: int) -> None:
        """Store channel ``i``'s solution and save."""
        self.theta[i] = theta
        self.info[i] = (objective, seconds, nfev)
        self.save()

    def save(self) -> None:
        """Write the checkpoint atomically (rank 0 only under MPI)."""
        if self.path is None or mpi_rank() != 0:  # under MPI only rank 0 writes
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, key=self.key, theta=self.theta, info=self.info, stage=self.stage)

        atomic_write_with(self.path, write)


def save_npy(path: Path, array: FloatArray) -> None:
    """``np.save`` to an open path (for :func:`~eorinfer.utils.io.atomic_write_with`)."""
    with open(path, "wb") as fh:
        np.save(fh, array)


def design_key(freqs: FreqsConfig, array: ArrayConfig, dcfg: DesignConfig, beam: BeamConfig,
               sky: SkyConfig, site: SiteConfig) -> str:
    """Hash of the settings a design depends on (not ``design.workers``).

    Parameters
    ----------
    freqs, array, dcfg, beam, sky, site
        The ``[freqs]``, ``[array]``, ``[design]``, ``[beam]``, ``[sky]`` and ``[site]``
        sections.

    Returns
    -------
    str
        The hash that keys the resume checkpoint.
    """
    body = {"freqs": to_dict(freqs), "array": to_dict(array), "design": to_dict(dcfg),
            "element": beam.element, "beam": to_dict(beam), "sky": to_dict(sky),
            "site": to_dict(site)}
    body["design"].pop("workers", None)
    return config_hash(body)
