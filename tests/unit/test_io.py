import os

import pytest

from eorinfer.utils.io import atomic_write_text, atomic_write_with


def test_atomic_write_replaces(tmp_path):
    p = tmp_path / "x.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert os.listdir(tmp_path) == ["x.txt"]


def test_failed_writer_leaves_old_file(tmp_path):
    p = tmp_path / "x.nc"
    atomic_write_text(p, "old")

    def boom(tmp):
        tmp.write_text("half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write_with(p, boom)
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["x.nc"]
