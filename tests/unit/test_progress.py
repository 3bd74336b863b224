"""Progress of long stages: a tqdm bar on a terminal, one line per interval in a log."""

from __future__ import annotations

import io
import sys

import pytest

from eorinfer.utils.console import (
    ProgressBar,
    ProgressLine,
    progress_bars,
    progress_meter,
    quiet_console,
)


class FakeTTY(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


N = 37


def test_terminal_stderr_drives_a_tqdm_bar_to_n(monkeypatch):
    from tqdm import tqdm

    err = FakeTTY()
    monkeypatch.setattr(sys, "stderr", err)
    meter = progress_meter("sbc dynesty", N, unit="draw")
    assert isinstance(meter, ProgressBar) and isinstance(meter.bar, tqdm)
    for i in range(N):
        meter(i + 1, "last ln L -3.2")
    assert meter.bar.n == N and meter.bar.total == N
    meter.close()
    text = err.getvalue()
    # stage, done/total, rate and time left are on the bar's last state
    last = text.replace("\r", "\n").strip().splitlines()[-1]
    assert last.startswith("sbc dynesty: 100%") and f"{N}/{N}" in last
    assert "draw/s" in last or "s/draw" in last
    assert "last ln L -3.2" in last
    assert "[00:00<00:00" in last  # tqdm's elapsed<remaining


def test_bar_is_moved_to_done_not_incremented(monkeypatch):
    monkeypatch.setattr(sys, "stderr", FakeTTY())
    with progress_meter("tolerance", 10) as meter:
        meter(4)
        meter(4)  # the same count again: no step
        meter(9)
        assert meter.bar.n == 9


def test_log_stderr_gets_interval_lines_and_no_bar(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    meter = progress_meter("sbc emcee", N, every_s=0.0, unit="draw")
    assert type(meter) is ProgressLine
    for i in range(N):
        meter(i + 1)
    meter.close()  # everything was shown already: no repeat
    lines = err.getvalue().splitlines()
    assert "\r" not in err.getvalue()
    assert len(lines) == N
    assert lines[0].startswith(f"  sbc emcee: 1/{N} (3 %), ") and "s left" in lines[0]
    assert lines[-1].startswith(f"  sbc emcee: {N}/{N} (100 %), ")


def test_log_lines_wait_for_the_interval_and_close_shows_the_end(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_meter("design", 5, every_s=3600.0) as meter:
        for i in range(5):
            meter(i + 1)
        assert err.getvalue() == ""  # within the interval: nothing yet
    (line,) = err.getvalue().splitlines()  # the end, once, when the stage closes
    assert line.startswith("  design: 5/5 (100 %), ") and line.endswith(" s")


@pytest.mark.parametrize("tty", [True, False])
def test_disabled_shows_nothing(monkeypatch, tty):
    err = FakeTTY() if tty else io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_meter("sbc", N, enabled=False, every_s=0.0) as meter:
        for i in range(N):
            meter(i + 1)
        meter.write("a message")
    assert err.getvalue() == "" and meter.n == N


def test_json_commands_get_lines_even_on_a_terminal(monkeypatch):
    err = FakeTTY()
    monkeypatch.setattr(sys, "stderr", err)
    assert progress_bars()
    with quiet_console(bars=False):
        assert not progress_bars()
        meter = progress_meter("tolerance", 3, every_s=0.0)
        assert type(meter) is ProgressLine
        meter(3)
    assert progress_bars()  # restored after the command
    assert err.getvalue() == "  tolerance: 3/3 (100 %), 0 s\n"


def test_emcee_draws_a_bar_over_its_steps_on_a_terminal(monkeypatch):
    """Sampling too (#24 item 6): emcee's steps drive a bar on a terminal; in a log its one
    line per convergence check stays."""
    import numpy as np

    from eorinfer.inference.likelihood import LinearGaussianLikelihood
    from eorinfer.inference.priors import Normal, PriorSet
    from eorinfer.samplers.emcee import EmceeSampler

    x = np.linspace(-0.4, 0.4, 20)
    like = LinearGaussianLikelihood(np.vander(x, 2, increasing=True), 1.0 - 2.0 * x,
                                    np.full(20, 0.05))
    priors = PriorSet(like.param_names, {k: Normal(0.0, 5.0) for k in like.param_names})
    sampler = EmceeSampler(walkers=8, steps=120, check_every=60)
    err = FakeTTY()
    monkeypatch.setattr(sys, "stderr", err)
    sampler.run(like, priors, seed=1, progress=True)
    last = err.getvalue().replace("\r", "\n").strip().splitlines()
    assert any(ln.startswith("emcee:") and "/120" in ln for ln in last)
    assert any("steps x" in ln and "tau_max" in ln for ln in last)  # the check lines
    log = io.StringIO()
    monkeypatch.setattr(sys, "stderr", log)
    sampler.run(like, priors, seed=1, progress=True)
    assert "/120" not in log.getvalue() and "tau_max" in log.getvalue()
