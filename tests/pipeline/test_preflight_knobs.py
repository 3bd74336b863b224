"""The size pre-flight (#21 item 2): honest estimates, fast refusals, no env cap needed.

- the estimates of :mod:`eorinfer.pipeline.preflight` agree with the peak that tracemalloc
  measures on small designs and simulations, within a factor 2.5 (upper side);
- estimating never builds what it counts (1e-7 MHz channels: milliseconds, kilobytes);
- the available memory is the machine's, the env var only an optional cap;
- every size row of ``tests/cli/bad_inputs_sizes.py`` is refused by a fresh process, with
  no ``EORINFER_MAX_MEMORY_GB``, within 20 s and under 1 GB (slow: one process per row);
- a prior that excludes the injected value is a warning, in the report too (#21 item 4).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import pytest

from eorinfer.config import load_config, write_config_complete
from eorinfer.errors import ConfigError, InputError
from eorinfer.pipeline import preflight as pf
from eorinfer.pipeline.defaults import default_config


def _rows() -> list[tuple]:
    path = Path(__file__).parents[1] / "cli" / "bad_inputs_sizes.py"
    spec = importlib.util.spec_from_file_location("_bad_inputs_sizes", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.CASES


SIZE_ROWS = [r for r in _rows() if r[4] == {"EORINFER_MAX_MEMORY_GB": ""}]


def _traced_peak(fn) -> float:
    """Peak bytes that ``fn()`` allocates (numpy buffers included), after a warm-up."""
    tracemalloc.start()
    try:
        fn()
        return float(tracemalloc.get_traced_memory()[1])
    finally:
        tracemalloc.stop()


@pytest.mark.slow  # 3 s of first-call set-up, then 1 s of design (8 s on a loaded machine)
def test_design_estimate_is_within_a_factor_2_5_of_the_measured_peak():
    from eorinfer.pipeline.assemble_design import element_beam, run_design

    small = ["array.size=3", "design.nside=4", "freqs.step_mhz=30", "sky.nside=8",
             "design.noise_lst_bins=2", "beam.element=gaussian"]
    cfg = default_config(["array.size=5", "design.nside=16", "freqs.step_mhz=10",
                          "sky.nside=64", "beam.element=gaussian"])
    element = element_beam(cfg)
    run_design(default_config(small), element=element)  # imports and caches first
    peak = _traced_peak(lambda: run_design(cfg, element=element))
    est = pf.design_estimate(cfg).bytes
    assert peak > 10e6  # arrays, not interpreter noise, dominate the measurement
    assert peak <= est <= 2.5 * peak, (est, peak)  # measured: est = 1.8 x peak


@pytest.mark.parametrize("sets", [["sky.nside=128", "freqs.step_mhz=2"],
                                  ["sky.nside=64", "freqs.step_mhz=5", "beam.kind=dipole"],
                                  ["sky.nside=256", "freqs.step_mhz=10"]])
def test_simulation_estimate_is_within_a_factor_2_of_the_measured_peak(sets):
    from eorinfer.pipeline.assemble_simulate import simulate

    simulate(load_config(None, ["sky.nside=8", "freqs.step_mhz=30"]), progress=False)
    cfg = load_config(None, sets)
    peak = _traced_peak(lambda: simulate(cfg, progress=False))
    est = pf.simulate_estimate(cfg).bytes
    assert peak > 10e6
    assert peak / 2 <= est <= 2 * peak, (est, peak)


def test_estimating_builds_nothing_it_counts():
    cfg = default_config(["freqs.step_mhz=1e-7", "array.size=301", "design.nside=8192"])
    t0 = time.perf_counter()
    pf.estimate(cfg, ["design", "simulate", "fit", "sbc", "compare", "tolerance"])
    assert time.perf_counter() - t0 < 2.0  # the imports it needs included
    peak = _traced_peak(lambda: pf.estimate(cfg, ["design", "simulate", "fit"]))
    assert peak < 20e6  # 6e8 channels and 9e4 antennas are counted, not allocated
    assert pf.n_channels(cfg) == 600_000_001
    with pytest.raises(InputError, match=r"raise freqs.step_mhz \(now 1e-07: fewer channels\)"):
        pf.check_memory(cfg, available=1e12)


def test_counts_of_the_array_match_the_layout():
    from eorinfer.design.layouts import make_layout

    for layout in ("grid", "grid_free", "line"):
        for size in (3, 7, 13):
            cfg = default_config([f"array.layout={layout}", f"array.size={size}"])
            lay = make_layout(cfg.array)
            ant, free, _ = pf._array_counts(cfg)
            assert (ant, free) == (lay.n_antennas, lay.n_free), (layout, size)


def test_the_machine_sets_the_limit_and_the_env_var_only_lowers_it(monkeypatch):
    monkeypatch.delenv("EORINFER_MAX_MEMORY_GB", raising=False)
    machine = pf.available_memory_bytes()
    assert 0 < machine < float("inf")
    assert machine <= pf._meminfo_available()
    monkeypatch.setenv("EORINFER_MAX_MEMORY_GB", "")
    assert pf.available_memory_bytes() == pytest.approx(machine, rel=0.2)
    monkeypatch.setenv("EORINFER_MAX_MEMORY_GB", "0.5")
    assert pf.available_memory_bytes() == min(0.5 * 2 ** 30, pf._meminfo_available())
    monkeypatch.setenv("EORINFER_MAX_MEMORY_GB", "lots")
    with pytest.raises(ConfigError, match="EORINFER_MAX_MEMORY_GB"):
        pf.available_memory_bytes()


def test_the_message_names_the_setting_furthest_from_its_default_first():
    est = pf.design_estimate(default_config(["design.nside=2048", "array.size=3"]))
    text = pf.remedy(default_config(["design.nside=2048", "array.size=3"]), est)
    assert text.startswith("lower design.nside (now 2048)")
    with pytest.raises(InputError) as err:
        pf.check_memory(default_config(["array.size=301"]), available=8 * 2 ** 30)
    line = str(err.value)
    assert "\n" not in line and "lower array.size (now 301)" in line
    assert "90601 x 90601 antenna covariance" in line and "8.0 GiB are available" in line


def test_a_long_step_is_a_warning_not_an_error():
    lines: list[str] = []
    cfg = load_config(None, ["observation.lst_bins=3000000", "sky.nside=64"])
    pf.check_memory(cfg, design=False, simulate=True, available=1e12, log=lines.append)
    assert len(lines) == 1 and lines[0].startswith("warning: the simulation may take")
    assert "observation.lst_bins (now 3000000)" in lines[0]


# The child reports its own peak resident memory when the command returns. It reads VmHWM
# from /proc/self/status (the high-water mark of this process's own address space, which
# starts afresh at exec), not getrusage's ru_maxrss: Linux carries ru_maxrss across fork and
# exec, so a child of a 1.9 GB pytest worker reports 1.9 GB before it has run a line.
_CHILD = ("import sys\nfrom eorinfer.cli import main\ntry:\n    rc = main(sys.argv[1:])"
          "\nfinally:\n    hwm = [ln.split()[1] for ln in open('/proc/self/status')"
          " if ln.startswith('VmHWM:')]\n    print('maxrss_kb', hwm[0], file=sys.stderr)"
          "\nsys.exit(rc)\n")


@pytest.mark.slow
@pytest.mark.parametrize("case", SIZE_ROWS, ids=[r[0] for r in SIZE_ROWS])
def test_refused_by_a_fresh_process_within_20_s_and_1_gb(case, tmp_path):
    name, argv, fragment, setup, _ = case
    if setup is not None:
        setup(tmp_path)
    env = {k: v for k, v in os.environ.items() if k != "EORINFER_MAX_MEMORY_GB"}
    args = [a.format(tmp=tmp_path, out=tmp_path / "out") for a in argv]
    t0 = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-c", _CHILD, *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=20)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{name}: not refused within 20 s")
    wall = time.monotonic() - t0
    text = proc.stderr
    assert proc.returncode == 2, text
    errors = [ln for ln in text.splitlines() if "error:" in ln]
    assert len(errors) == 1 and fragment in errors[0] and "Traceback" not in text, text
    rss = int(text.rsplit("maxrss_kb", 1)[1].split()[0]) * 1024
    assert wall < 20.0 and rss < 2 ** 30, (wall, rss)


def test_a_prior_that_excludes_the_truth_is_a_warning_in_the_report(tmp_path):
    from eorinfer.pipeline.checks import check_sampling, prior_warnings
    from eorinfer.pipeline.report_verdicts import verdict_sections

    cfg = default_config(["priors.zJ.min=22", "priors.zJ.max=26"])
    lines = prior_warnings(cfg)
    assert lines == ["warning: the prior of zJ [22, 26] excludes the injected value zJ = 20: "
                     "the fit cannot recover it (widen priors.zJ or change signal.params.zJ)"]
    said: list[str] = []
    assert check_sampling(cfg, log=said.append) == lines == said  # not an error
    said.clear()
    assert pf.check_run(cfg, log=said.append) == lines  # eorinfer run: on the console
    assert lines[0] in said
    assert prior_warnings(default_config()) == []
    write_config_complete(cfg, tmp_path, {"command": "eorinfer run"})
    (tmp_path / "fit").mkdir()
    (tmp_path / "fit" / "verdicts.json").write_text(json.dumps(
        {"converged": True, "lines": [], "samplers": {}}))
    texts = [getattr(b, "text", "") for b in verdict_sections(tmp_path)[0].blocks]
    assert any(t.startswith("WARNING: the prior of zJ [22, 26] excludes") for t in texts)


def test_a_design_file_of_this_configuration_passes(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "_rows_setup", Path(__file__).parents[1] / "cli" / "bad_inputs_sizes.py")
    rows = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rows)
    rows.design7(tmp_path)
    rows.design_of_positions(tmp_path)
    toml = tmp_path / "station.toml"
    pf.check_design_file(load_config(toml, [f"design.file={tmp_path}/d7.nc", "array.size=7"]))
    pf.check_design_file(load_config(toml, [f"design.file={tmp_path}/dfile.nc",
                                            "array.layout=file",
                                            f"array.positions_file={tmp_path}/pos_a.txt"]))
    with pytest.raises(InputError, match="array.size is 7, the configuration's array.size = 5"):
        pf.check_design_file(load_config(toml, [f"design.file={tmp_path}/d7.nc"]))
    # a measured spectrum decides the channels: only the array is compared
    pf.check_design_file(load_config(toml, [f"design.file={tmp_path}/d7.nc", "array.size=7",
                                            "freqs.step_mhz=10", "data.file=x.txt"]))


def test_a_cgroup_limit_counts_less_its_usage_but_not_the_page_cache(tmp_path):
    (tmp_path / "memory.max").write_text("1073741824\n")
    (tmp_path / "memory.current").write_text("536870912\n")
    (tmp_path / "memory.stat").write_text("anon 268435456\ninactive_file 268435456\n")
    room = pf._room(str(tmp_path), "memory.max", "memory.current", "inactive_file ")
    assert room == 1073741824 - (536870912 - 268435456)  # 768 MiB
    (tmp_path / "memory.max").write_text("max\n")
    assert pf._room(str(tmp_path), "memory.max", "memory.current", "inactive_file ") == float(
        "inf")
    (tmp_path / "memory.limit_in_bytes").write_text("9223372036854771712\n")  # v1: no limit
    assert pf._room(str(tmp_path), "memory.limit_in_bytes", "memory.current",
                    "total_inactive_file ") == float("inf")
    assert pf._cgroup_room() > 0


def test_the_sbc_estimate_counts_the_samplers_sbc_runs():
    """``sbc.samplers`` run one after another per draw: the time adds up, the memory is the
    largest fit's, and a plug-in is estimated as a nested sampler and says so."""
    def sbc(names):
        cfg = load_config(None, overrides=["sbc.samplers=[" + ", ".join(
            f'"{n}"' for n in names) + "]"])
        return pf.study_estimates(cfg, "sbc")[0]

    emcee, dynesty, both = sbc(["emcee"]), sbc(["dynesty"]), sbc(["emcee", "dynesty"])
    assert both.flops == pytest.approx(emcee.flops + dynesty.flops, rel=1e-12)
    draws = load_config(None).sbc.n
    per_draw = {e: e.bytes - [t for t in e.terms if "prior draws" in t[0]][0][1]
                for e in (emcee, dynesty, both)}
    assert per_draw[both] == max(per_draw[emcee], per_draw[dynesty]) and draws > 1
    assert not any("referee" in t[0] for t in both.terms)  # an SBC fit runs no referee
    nautilus = sbc(["nautilus"])
    assert nautilus.flops == dynesty.flops
    assert any(t[0].startswith("nautilus (estimated as dynesty") for t in nautilus.terms)
