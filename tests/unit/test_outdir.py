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


def _killed_writer_leftovers(folder):
    """Temporary files of eorinfer's own writer, as a killed process would leave them.

    The writer makes the name; a hard link keeps the file when the writer cleans up after the
    exception, and it is moved back to the writer's name.
    """
    from eorinfer.utils import io

    left = []
    for target in (folder / "design.nc", folder / "fit" / "emcee.h5"):
        with pytest.raises(KeyboardInterrupt), io.atomic_path(target) as tmp:
            tmp.write_text("half")
            os.link(tmp, target.parent / "held")
            name = tmp
            raise KeyboardInterrupt
        left.append((target.parent / "held").rename(name))
    return left


def test_claim_removes_only_the_temp_files_of_its_own_writer(tmp_path):
    from eorinfer.config import load_config, write_config_complete

    write_config_complete(load_config(None), tmp_path, {"command": "run"})
    (tmp_path / "fit").mkdir()
    left = _killed_writer_leftovers(tmp_path)
    assert all(".eorinfer-" in p.name for p in left)
    # another program's hidden temporary files, here and below a symlink to another folder
    other = tmp_path.parent / (tmp_path.name + "-other")
    (other / "thesis").mkdir(parents=True)
    foreign = [tmp_path / ".ubuntu.iso.part", tmp_path / ".chapter3.tex.tmp",
               tmp_path / "fit" / ".x.tmp", tmp_path / ".design.abc123.tmp.nc",
               other / ".y.part", other / "thesis" / ".z.tmp",
               other / ".design.nc.eorinfer-abcdefgh.tmp"]
    for p in foreign:
        p.write_text("not ours")
    (tmp_path / "figures").symlink_to(other, target_is_directory=True)
    (tmp_path / "deep" / "fit").mkdir(parents=True)
    deep = tmp_path / "deep" / "fit" / ".emcee.h5.eorinfer-abcdefgh.tmp"
    deep.write_text("below a folder eorinfer does not write")
    keep = tmp_path / "design.nc"
    keep.write_text("whole")
    claim_outdir(tmp_path, "run")
    release_lock(tmp_path)
    assert not any(p.exists() for p in left)
    assert all(p.read_text() == "not ours" for p in foreign) and deep.exists() and keep.exists()


@pytest.mark.parametrize("setup", ["file", "hidden", "subfolder"])
def test_a_foreign_folder_is_refused_and_left_alone(tmp_path, setup):
    home = tmp_path / "home"
    (home / "projects").mkdir(parents=True)
    part = home / "projects" / ".ubuntu.iso.part"
    part.write_text("x")
    if setup == "file":
        (home / "notes.txt").write_text("mine")
    elif setup == "hidden":
        (home / ".bashrc").write_text("mine")
    before = sorted(str(p) for p in home.rglob("*"))
    with pytest.raises(InputError, match="is not empty and holds no eorinfer run or products"):
        claim_outdir(home, "simulate")
    assert sorted(str(p) for p in home.rglob("*")) == before and part.read_text() == "x"


def test_an_empty_folder_is_claimed_and_marked_then_unmarked_if_unused(tmp_path):
    from eorinfer.utils.outdir import OWNER_MARK, holds_products

    (tmp_path / "out").mkdir()
    claim_outdir(tmp_path / "out", "simulate")
    assert holds_products(tmp_path / "out") and (tmp_path / "out" / OWNER_MARK).is_file()
    (tmp_path / "out" / "spectrum.nc").write_text("a product")
    release_lock(tmp_path / "out")
    assert (tmp_path / "out" / OWNER_MARK).is_file()  # it now holds products: the mark stays
    claim_outdir(tmp_path / "out", "simulate")  # and it is ours on the next call
    release_lock(tmp_path / "out")
    claim_outdir(tmp_path / "empty", "simulate")
    release_lock(tmp_path / "empty")
    assert not (tmp_path / "empty").exists()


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
