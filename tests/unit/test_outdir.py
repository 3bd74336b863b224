"""Output-folder helpers: names, writability, ownership, the lock, temp files, the umask."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import pytest

from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.outdir import (
    LOCK_NAME,
    acquire_lock,
    check_owner,
    check_run_name,
    claim_outdir,
    release_lock,
)


@pytest.mark.parametrize("name", ["", ".", "..", "../x", "a/b", "/abs", ".hidden", "-opt",
                                  "a..b", "a b", "x\\y"])
def test_bad_run_names(name):
    with pytest.raises(ConfigError, match="plain folder name"):
        check_run_name(name)


@pytest.mark.parametrize("name", ["default", "paper_example", "run-2.v1", "A+B"])
def test_good_run_names(name):
    assert check_run_name(name) == name


def test_owner_is_the_command_that_made_the_folder(tmp_path):
    from eorinfer.config import load_config, write_config_complete

    write_config_complete(load_config(None), tmp_path, {"command": "simulate"})
    check_owner(tmp_path, "simulate")
    with pytest.raises(InputError, match="holds the products of `eorinfer simulate`"):
        check_owner(tmp_path, "design")


def test_lock_refuses_a_second_holder_and_reports_a_stale_one(tmp_path):
    acquire_lock(tmp_path, "run")
    info = json.loads((tmp_path / LOCK_NAME).read_text())
    assert info["pid"] == os.getpid() and info["command"] == "run"
    # another process cannot take it while this one holds it
    code = ("import sys; from eorinfer.utils.outdir import acquire_lock\n"
            f"acquire_lock({str(tmp_path)!r}, 'design')")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode != 0 and f"in use by process {os.getpid()}" in res.stderr
    release_lock(tmp_path)
    assert not (tmp_path / LOCK_NAME).exists()
    # a lock file left by a dead process is taken over, and said so
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    import socket

    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": int(dead), "command": "run",
                                                  "host": socket.gethostname(),
                                                  "started_utc": "then"}))
    lines = []
    acquire_lock(tmp_path, "run", log=lines.append)
    release_lock(tmp_path)
    assert len(lines) == 1 and f"stale lock in {tmp_path.resolve()} from process {dead}" in \
        lines[0] and "no longer running" in lines[0]


def test_claim_removes_temp_files_of_a_killed_writer(tmp_path):
    (tmp_path / "fit").mkdir()
    left = [tmp_path / ".design.abc123.tmp.nc", tmp_path / "fit" / ".emcee.h5.x.tmp",
            tmp_path / ".map.fits.q.part"]
    for p in left:
        p.write_text("half")
    keep = tmp_path / "design.nc"
    keep.write_text("whole")
    claim_outdir(tmp_path, "run")
    release_lock(tmp_path)
    assert not any(p.exists() for p in left) and keep.exists()


def test_claim_makes_nothing_it_does_not_use(tmp_path):
    claim_outdir(tmp_path / "a" / "b", "run")
    release_lock(tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_written_files_follow_the_umask(tmp_path, umask):
    code = (f"import os; os.umask({umask}); import xarray as xr\n"
            "from eorinfer.utils.io import atomic_write_text, write_netcdf\n"
            f"atomic_write_text({str(tmp_path / 'a.txt')!r}, 'x')\n"
            f"write_netcdf(xr.Dataset({{'v': ('n', [1.0])}}), {str(tmp_path / 'b.nc')!r})\n")
    subprocess.run([sys.executable, "-c", code], check=True)
    for name in ("a.txt", "b.nc"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask, name


def test_reading_the_umask_leaves_it_unchanged():
    import eorinfer.utils.io as io

    now = os.umask(0o027)
    os.umask(now)
    io._UMASK = None
    assert io.current_umask() == now
    assert os.umask(now) == now  # still what it was
