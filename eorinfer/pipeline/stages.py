"""A small stage runner with a resume ledger (``stages.json``).

Every stage of ``eorinfer run`` is a :class:`Stage`: a name and a function
``func(ctx) -> StageOutput`` that writes its files atomically into the run folder and returns
their names plus a small JSON-serialisable summary (numbers the report quotes). After a stage
finishes, :class:`Ledger` records it in ``stages.json`` (name, finished time, wall seconds,
output files with their size and SHA-256, config hash, summary), written atomically. On a
rerun with the same configuration, a stage is skipped only if its record exists and every
output file is still the file the stage wrote (same size and SHA-256; a record without
checksums, from an older ledger, needs its netCDF files to open). A product that is missing,
changed or unreadable is reported, and its stage and every later stage run again (their old
products removed first), so an interrupted or damaged run resumes from the last intact stage.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.interrupt import raise_pending
from eorinfer.utils.io import atomic_write_text

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig

LEDGER_NAME = "stages.json"
LEDGER_FORMAT = 2


def file_checksum(path: str | os.PathLike[str]) -> str:
    """``"<size in bytes>:<SHA-256 hex>"`` of a file."""
    from eorinfer.utils.io import sha256_file

    hexdigest, size = sha256_file(path)
    return f"{size}:{hexdigest}"


def product_problem(path: Path, checksum: str | None) -> str | None:
    """Why a recorded product cannot be trusted (None when it is intact).

    Parameters
    ----------
    path : pathlib.Path
        The file.
    checksum : str or None
        What :func:`file_checksum` gave when the stage finished (None: an older ledger; then a
        netCDF file must at least open).
    """
    if not path.is_file():
        return "is missing"
    if checksum is not None:
        got = file_checksum(path)
        if got != checksum:
            size, _, _ = checksum.partition(":")
            now, _, _ = got.partition(":")
            what = f"{now} bytes instead of {size}" if now != size else "same size, other content"
            return f"changed since the stage finished ({what})"
        return None
    if path.suffix == ".nc":
        try:
            import h5py

            with h5py.File(path, "r"):
                pass
        except OSError as exc:
            return f"does not open as netCDF ({exc})"
    return None


@dataclass(frozen=True)
class StageOutput:
    """What a stage function returns.

    Attributes
    ----------
    outputs : tuple of str
        Files written, relative to the run folder.
    summary : dict
        Small JSON-serialisable record of the stage's key numbers.
    """

    outputs: tuple[str, ...] = ()
    summary: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class StageRecord:
    """One finished stage in the ledger.

    Attributes
    ----------
    name : str
    finished_utc : str
        ISO time the stage finished.
    wall_s : float
        Wall-clock duration, s.
    outputs : tuple of str
        Files written, relative to the run folder.
    config_hash : str
        Hash of the configuration the stage ran with.
    summary : dict
    checksums : dict of str -> str
        ``file -> "size:sha256"`` of every output (:func:`file_checksum`).
    """

    name: str
    finished_utc: str
    wall_s: float
    outputs: tuple[str, ...]
    config_hash: str
    summary: dict[str, Any] = field(default_factory=dict)
    checksums: dict[str, str] = field(default_factory=dict)


@dataclass
class StageContext:
    """What a stage function receives.

    Attributes
    ----------
    cfg : AnalysisConfig
        The resolved configuration of the run.
    outdir : pathlib.Path
        The run folder.
    progress : bool
        Show progress bars / log lines on stderr.
    summaries : dict
        Summaries of the stages finished so far (also those finished in an earlier run).
    log : callable
        ``log(message)`` for progress lines on stderr.
    config_hash : str
        Hash of the configuration (set by :func:`run_stages`).
    verbose : bool
        Per-item detail (one line per designed channel).
    plots : bool
        Draw the figures (``--no-plots``: the report lists them as not drawn).
    """

    cfg: AnalysisConfig
    outdir: Path
    progress: bool = True
    verbose: bool = False
    plots: bool = True
    summaries: dict[str, dict[str, Any]] = field(default_factory=dict)
    log: Callable[[str], None] = lambda message: None
    config_hash: str = ""

    def path(self, name: str) -> Path:
        """Absolute path of a file of the run folder."""
        return self.outdir / name


@dataclass(frozen=True)
class Stage:
    """A named step of the pipeline.

    Attributes
    ----------
    name : str
    func : callable
        ``func(ctx: StageContext) -> StageOutput``.
    doc : str
        One line shown in the progress log and the report.
    always : bool
        Run even when finished before (the report, which also collects studies such as
        ``compare/`` added to the folder after the run).
    scratch : tuple of str
        Files or folders (relative to the run folder) removed, with the outputs, before a
        finished stage runs again (e.g. the fit's checkpoints, which would otherwise be
        resumed instead of redone).
    """

    name: str
    func: Callable[[StageContext], StageOutput]
    doc: str = ""
    always: bool = False
    scratch: tuple[str, ...] = ()


class Ledger:
    """The ``stages.json`` record of finished stages of one run folder.

    Parameters
    ----------
    outdir : path
        Run folder.
    """

    def __init__(self, outdir: str | os.PathLike[str]) -> None:
        self.outdir = Path(outdir)
        self.records: dict[str, StageRecord] = {}
        p = self.path
        if p.is_file():
            try:
                data = json.loads(p.read_text(encoding="utf-8"))
                for rec in data.get("stages", []):
                    rec["outputs"] = tuple(rec.get("outputs", ()))
                    rec["checksums"] = dict(rec.get("checksums", {}))
                    self.records[rec["name"]] = StageRecord(**rec)
            except (ValueError, KeyError, TypeError) as exc:
                raise InputError(f"{str(p)!r} is not a valid stage ledger ({exc}); remove it "
                                 "or use --force to start the run again") from exc

    @property
    def path(self) -> Path:
        """Location of ``stages.json``."""
        return self.outdir / LEDGER_NAME

    def problems(self, name: str) -> list[str]:
        """``"<file> <why>"`` for each output of a recorded stage that cannot be trusted."""
        rec = self.records.get(name)
        if rec is None:
            return []
        out = []
        for f in rec.outputs:
            why = product_problem(self.outdir / f, rec.checksums.get(f))
            if why is not None:
                out.append(f"{f} {why}")
        return out

    def purge(self, stage: Stage) -> None:
        """Remove the recorded outputs and the scratch files of a stage about to run again."""
        rec = self.records.get(stage.name)
        names = list(rec.outputs) if rec is not None else []
        for rel in [*names, *stage.scratch]:
            p = self.outdir / rel
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            elif p.exists():
                p.unlink()

    def check_hash(self, config_hash: str) -> None:
        """Raise if the ledger holds stages of another configuration."""
        other = {r.config_hash for r in self.records.values()} - {config_hash}
        if other:
            raise ConfigError(str(self.path), sorted(other)[0],
                              f"stages of the same configuration (hash {config_hash}); use "
                              "another --out folder, or --force to start over")

    def record(self, rec: StageRecord) -> None:
        """Add (or replace) a finished stage and rewrite the ledger atomically."""
        self.records[rec.name] = rec
        self.save()

    def forget(self, names: Iterable[str]) -> None:
        """Drop stages (e.g. those downstream of a stage that runs again)."""
        for name in names:
            self.records.pop(name, None)
        self.save()

    def save(self) -> None:
        """Write ``stages.json`` atomically."""
        body = {"format_version": LEDGER_FORMAT,
                "stages": [asdict(r) for r in self.records.values()]}
        atomic_write_text(self.path, json.dumps(body, indent=1, default=_json_default) + "\n")

    def timings(self) -> list[tuple[str, float]]:
        """(stage, wall seconds) in the order the stages finished."""
        recs = sorted(self.records.values(), key=lambda r: r.finished_utc)
        return [(r.name, r.wall_s) for r in recs]


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def run_stages(stages: list[Stage], ctx: StageContext, config_hash: str, *,
               ledger: Ledger | None = None) -> Ledger:
    """Run the stages in order, skipping those already finished with this configuration.

    Once a stage has to run again, every later stage runs again too (its inputs changed).

    Parameters
    ----------
    stages : list of Stage
    ctx : StageContext
    config_hash : str
        Hash of the resolved configuration (recorded with each stage).
    ledger : Ledger, optional
        Ledger of ``ctx.outdir`` (read from disk when not given).

    Returns
    -------
    Ledger
        The ledger with every stage recorded.
    """
    ledger = ledger or Ledger(ctx.outdir)
    ledger.check_hash(config_hash)
    ctx.config_hash = config_hash
    rerun = False
    n = len(stages)
    for i, stage in enumerate(stages):
        raise_pending()  # a swallowed interrupt stops here, the finished stages recorded
        rec = ledger.records.get(stage.name)
        if not rerun and rec is not None and not stage.always and rec.config_hash == config_hash:
            bad = ledger.problems(stage.name)
            if not bad:
                ctx.summaries[stage.name] = dict(rec.summary)
                ctx.log(f"[{i + 1}/{n}] {stage.name}: done earlier ({rec.wall_s:.1f} s), "
                        "skipped (products verified)")
                continue
            for why in bad:
                ctx.log(f"[{i + 1}/{n}] {stage.name}: {why}: this stage and the "
                        f"{n - i - 1} after it run again")
        if not rerun:
            for later in stages[i:]:  # finished before: their products are stale now
                if later.name in ledger.records and not later.always:
                    ledger.purge(later)
            ledger.forget(s.name for s in stages[i:])
        rerun = True
        ctx.log(f"[{i + 1}/{n}] {stage.name}: {stage.doc}")
        t0 = time.perf_counter()
        out = stage.func(ctx)
        wall = time.perf_counter() - t0
        sums = {f: file_checksum(ctx.outdir / f) for f in out.outputs
                if (ctx.outdir / f).is_file()}
        rec = StageRecord(name=stage.name,
                          finished_utc=_dt.datetime.now(_dt.UTC).isoformat(timespec="microseconds"),
                          wall_s=round(wall, 3), outputs=tuple(out.outputs),
                          config_hash=config_hash,
                          summary=json.loads(json.dumps(out.summary, default=_json_default)),
                          checksums=sums)
        ledger.record(rec)
        ctx.summaries[stage.name] = rec.summary
        ctx.log(f"[{i + 1}/{n}] {stage.name}: finished in {wall:.1f} s")
    return ledger
