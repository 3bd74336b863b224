"""`eorinfer run` folders that cannot be damaged: verified resume, lock, interrupts, quiet log."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_run_end_to_end import TINY

from eorinfer.cli import main
from eorinfer.utils.outdir import LOCK_NAME

UP_TO_INJECT = "run.stages=['design', 'prune', 'simulate', 'inject']"
ENV = {**os.environ, "MPLBACKEND": "Agg"}


def _args(out: Path, *extra: str) -> list[str]:
    args = ["run", "--out", str(out)]
    for o in (*TINY, *extra):
        args += ["--set", o]
    return args


def _ledger(out: Path) -> dict:
    try:
        return {s["name"]: s for s in json.loads((out / "stages.json").read_text())["stages"]}
    except (FileNotFoundError, ValueError):
        return {}


def _values(path: Path) -> dict[str, np.ndarray]:
    """The numbers of a product (netCDF variables; a fit result's samples and weights)."""
    if path.parent.name == "fit" and path.stem in ("emcee", "dynesty"):
        from eorinfer.products.result_io import read_result

        res = read_result(path)
        return {"samples": np.asarray(res.samples), "weights": np.asarray(res.weights)}
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return {k: np.asarray(ds[k].values) for k in ds.data_vars}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(
        np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a)


def _corrupt_each(out: Path, args: list[str], capsys, stages: tuple[str, ...] = ()) -> None:
    """Truncate every finished product in turn; the rerun must redo it and reproduce it.

    ``stages``: damage only the products of these stages (default all but the report); every
    product is compared after each rerun.
    """
    assert main(args) == 0
    capsys.readouterr()
    ledger = _ledger(out)
    products = [f for s in ledger.values() if s["name"] != "report" for f in s["outputs"]]
    reference = {f: _values(out / f) for f in products}
    damaged = [f for s in ledger.values() if s["name"] != "report"
               and (not stages or s["name"] in stages) for f in s["outputs"]]
    for f in damaged:
        stage = next(s["name"] for s in ledger.values() if f in s["outputs"])
        before = _ledger(out)[stage]["finished_utc"]
        data = (out / f).read_bytes()
        (out / f).write_bytes(data[: len(data) // 2])  # truncated, as by a full disk
        assert main(args) == 0
        err = capsys.readouterr().err
        assert f"{stage}: {f} changed since the stage finished" in err, err
        assert "this stage and the" in err
        assert _ledger(out)[stage]["finished_utc"] != before, f"{stage} was not redone"
        for g in products:
            assert _same(_values(out / g), reference[g]), f"{g} differs after redoing {stage}"


def test_damaged_products_are_redone(tmp_path, capsys):
    out = tmp_path / "run"
    _corrupt_each(out, _args(out, UP_TO_INJECT) + ["--json"], capsys)


@pytest.mark.slow
def test_damaged_fit_products_are_redone_and_the_result_is_unchanged(tmp_path, capsys):
    # the earlier stages' products are damaged in the default-suite test above
    out = tmp_path / "run"
    _corrupt_each(out, _args(out) + ["--json"], capsys, stages=("fit",))


def test_missing_and_deleted_products(tmp_path, capsys):
    out = tmp_path / "run"
    args = _args(out, UP_TO_INJECT) + ["--json"]
    assert main(args) == 0
    (out / "data.nc").unlink()
    capsys.readouterr()
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "inject: data.nc is missing" in err
    assert "design: done earlier" in err and "products verified" in err


def test_concurrent_run_refused_then_stale_lock_detected(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "eorinfer", *_args(out)]
    holder = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=ENV)
    try:
        t0 = time.time()
        while not (out / LOCK_NAME).is_file() and time.time() - t0 < 120:
            time.sleep(0.05)
        assert (out / LOCK_NAME).is_file()
        second = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=ENV)
        assert holder.poll() is None, "the first run ended before the second started"
        assert second.returncode == 2
        assert f"is in use by process {holder.pid}" in second.stderr
        assert "Traceback" not in second.stderr
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert (out / LOCK_NAME).is_file()  # a killed process cannot clean up
    third = subprocess.run([sys.executable, "-m", "eorinfer",
                            *_args(out, "run.stages=['design']")],
                           capture_output=True, text=True, timeout=300, env=ENV)
    assert third.returncode == 0, third.stderr[-2000:]
    assert f"stale lock in {out.resolve()} from process {holder.pid}" in third.stderr
    assert "no longer running" in third.stderr
    assert not (out / LOCK_NAME).exists()  # released at the end


@pytest.mark.slow
def test_sigterm_during_sampling_writes_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "eorinfer",
           *_args(out, "sampler.emcee.steps=200000", "sampler.name=emcee",
                  "sampler.checkpoint_every_s=3600")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=ENV)
    try:
        t0 = time.time()
        while "inject" not in _ledger(out) and time.time() - t0 < 300:
            time.sleep(0.1)
        time.sleep(4.0)  # into the (long) emcee run
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err[-2000:]
    assert "interrupted (SIGTERM); checkpoint written:" in err and "emcee.h5" in err, err
    import h5py

    with h5py.File(out / "fit" / "emcee.h5", "r") as f:
        assert int(f["mcmc"].attrs["iteration"]) > 0
    assert not (out / LOCK_NAME).exists()
    assert not list(out.rglob(".*.tmp*"))


@pytest.mark.slow
def test_default_run_log_is_quiet(tmp_path):
    """The built-in default run, stderr to a file: our lines only, under 5 KB."""
    log = tmp_path / "run.log"
    with open(log, "w") as fh:
        res = subprocess.run([sys.executable, "-m", "eorinfer", "run", "--out",
                              str(tmp_path / "run")], stdout=subprocess.DEVNULL, stderr=fh,
                             env=ENV, timeout=1200)
    text = log.read_text()
    assert res.returncode == 0, text[-2000:]
    assert log.stat().st_size < 5000, text
    for noise in ("WARNING:", "Warning:", "warning (", "Shape validation", "\r", "contours",
                  "enlargement"):
        assert noise not in text, f"{noise!r} in the log:\n{text}"
    # our own checks may warn (e.g. the design's weight-change bound on this small array);
    # they say which check in parentheses, unlike logging's or warnings' formats
    ours = [ln for ln in text.splitlines() if "WARNING" in ln]
    assert all(ln.strip().startswith("WARNING (") for ln in ours), ours
    assert "design: 50 MHz" not in text  # per-channel lines only with --verbose
