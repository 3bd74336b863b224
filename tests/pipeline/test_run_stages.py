"""Stage runner: ledger, resume after an interruption, refusal of a different config."""

from __future__ import annotations

import json

import pytest

from eorinfer.errors import ConfigError
from eorinfer.pipeline.stages import Ledger, Stage, StageContext, StageOutput, run_stages
from eorinfer.utils.io import atomic_write_text


def _stages(calls, fail_at=None):
    def make(name):
        def func(ctx):
            calls.append(name)
            if name == fail_at:
                raise KeyboardInterrupt
            atomic_write_text(ctx.path(f"{name}.txt"), name)
            return StageOutput((f"{name}.txt",), {"value": len(calls)})
        return Stage(name, func, f"stage {name}")
    return [make(n) for n in ("a", "b", "c")]


def test_resume_runs_only_unfinished_stages(tmp_path):
    calls = []
    with pytest.raises(KeyboardInterrupt):
        run_stages(_stages(calls, fail_at="b"), StageContext(None, tmp_path), "h1")
    assert calls == ["a", "b"]
    ledger = json.loads((tmp_path / "stages.json").read_text())
    assert [s["name"] for s in ledger["stages"]] == ["a"]
    calls.clear()
    ctx = StageContext(None, tmp_path)
    led = run_stages(_stages(calls), ctx, "h1")
    assert calls == ["b", "c"]  # a is not lost and not redone
    assert ctx.summaries["a"] == {"value": 1}
    assert [n for n, _ in led.timings()] == ["a", "b", "c"]
    calls.clear()
    run_stages(_stages(calls), StageContext(None, tmp_path), "h1")
    assert calls == []


def test_missing_output_reruns_that_stage_and_later_ones(tmp_path):
    calls = []
    run_stages(_stages(calls), StageContext(None, tmp_path), "h1")
    (tmp_path / "b.txt").unlink()
    calls.clear()
    run_stages(_stages(calls), StageContext(None, tmp_path), "h1")
    assert calls == ["b", "c"]


def test_other_config_is_refused(tmp_path):
    run_stages(_stages([]), StageContext(None, tmp_path), "h1")
    with pytest.raises(ConfigError, match="same configuration"):
        run_stages(_stages([]), StageContext(None, tmp_path), "h2")


def test_corrupt_ledger_is_a_clear_error(tmp_path):
    (tmp_path / "stages.json").write_text("{not json")
    from eorinfer.errors import InputError

    with pytest.raises(InputError, match="not a valid stage ledger"):
        Ledger(tmp_path)


def test_always_stage_reruns_alone(tmp_path):
    calls = []
    stages = _stages(calls)
    stages[-1] = Stage("c", stages[-1].func, "c", always=True)
    run_stages(stages, StageContext(None, tmp_path), "h1")
    calls.clear()
    run_stages(stages, StageContext(None, tmp_path), "h1")
    assert calls == ["c"]
