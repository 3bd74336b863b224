"""Writing the tolerance study: ``tolerance.csv``, ``tolerance_summary.csv``, ``tolerance.json``."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from eorinfer.pipeline.tolerance_table import ToleranceResult
from eorinfer.utils.io import atomic_write_text
from eorinfer.utils.jsonable import jsonable


def _write_csv(path: Path, rows: list[Mapping[str, Any]]) -> Path:
    import csv
    import io

    buf = io.StringIO()
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    writer = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return atomic_write_text(path, buf.getvalue())


def write_tolerance(result: ToleranceResult, outdir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write the tables and the full record atomically.

    ``tolerance.csv`` has one row per draw, ``tolerance_summary.csv`` one per (kind, level),
    ``tolerance.json`` everything with provenance.

    Parameters
    ----------
    result : ToleranceResult
    outdir : path

    Returns
    -------
    dict of str -> pathlib.Path
    """
    from eorinfer.utils.provenance import provenance

    out = Path(outdir)
    paths = {"table": _write_csv(out / "tolerance.csv", result.rows),
             "summary": _write_csv(out / "tolerance_summary.csv", result.summary)}
    body = {"summary": result.summary, "thresholds": result.thresholds,
            "reference": result.reference, "meta": {**result.meta, **provenance()},
            "rows": result.rows}
    paths["json"] = atomic_write_text(out / "tolerance.json",
                                      json.dumps(jsonable(body), indent=1, default=float))
    return paths
