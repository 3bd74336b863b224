"""The quiet console: known third-party noise dropped, other warnings once, progress lines."""

from __future__ import annotations

import logging
import warnings

from eorinfer.utils.console import ProgressLine, dropped, progress_bars, quiet_console


def _warn_from(module: str, text: str) -> None:
    warnings.warn_explicit(text, UserWarning, f"/x/site-packages/{module}/core.py", 10)


def test_known_messages_are_dropped_and_counted(capsys):
    before = dropped().get("corner: Too few points to create valid contours", 0)
    with quiet_console():
        for _ in range(3):
            logging.warning("Too few points to create valid contours")
        _warn_from("dynesty", "The enlargement factor for the ellipsoidal bounds determined")
    err = capsys.readouterr().err
    assert "contours" not in err and "enlargement" not in err
    assert dropped()["corner: Too few points to create valid contours"] == before + 3


def test_other_warnings_show_once_per_place(capsys):
    with quiet_console():
        for i in range(19):
            with warnings.catch_warnings():  # resets the registry, as arviz/xarray do
                _warn_from("somepkg", f"something odd ({i})\nsecond line")
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln]
    assert lines == ["warning (somepkg): something odd (0)"]


def test_arviz_shape_message_is_dropped(capsys):
    from eorinfer.products.result_io import _az

    az = _az()
    az._log.warning("Shape validation failed: input_shape: (1, 900), minimum_shape: (2, 4)")
    assert "Shape validation" not in capsys.readouterr().err


def test_progress_lines_are_periodic(capsys):
    line = ProgressLine("emcee steps", 100, every_s=0.0)
    line(50)
    line.every_s = 3600.0
    line(60)  # too soon: nothing
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("  emcee steps: 50/100 (50 %)")
    assert progress_bars() is False  # pytest's captured stderr is not a terminal


def test_progress_log_prints_on_stderr_only_when_enabled(capsys):
    from eorinfer.utils.console import progress_log

    progress_log(True, "sbc emcee: ")("draw 1/3")
    progress_log(False, "sbc emcee: ")("draw 2/3")
    out = capsys.readouterr()
    assert out.out == "" and out.err == "sbc emcee: draw 1/3\n"
