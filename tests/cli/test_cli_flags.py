"""One spelling per flag: the shared flags on every command, no config key repeated as a flag,
the old spellings working (with one line on stderr), and bad overrides refused in one line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import typing

import pytest

from eorinfer.cli import COMMANDS, build_parser, main
from eorinfer.config import AnalysisConfig

#: commands that write files (and so take --out, --json, --quiet)
WRITERS = ("simulate", "design", "prune", "signal", "fit", "run", "compare", "tolerance", "sbc")
#: commands that draw figures the command itself can skip
PLOTTERS = ("simulate", "design", "prune", "signal", "fit", "run", "tolerance", "sbc")
#: commands that continue an earlier run (fit on request, the others always)
RESUMERS = ("fit", "run", "design", "tolerance")
#: visible flags whose name is also a config key, and why they stay
NOT_CONFIG_KEYS = {
    ("prune", "--design"): "a design.nc to prune; the design-file key is unified by #10 (B)",
    ("signal", "--param"): "one entry of signal.params (NAME=VALUE), the spelling #10 asks for",
    ("signal", "--freqs"): "the model's grid START:STOP:STEP (default 40-200 MHz), not [freqs]",
}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = dict(sub.choices)
    sky = next(a for a in out["sky"]._actions if isinstance(a, argparse._SubParsersAction))
    out["sky download"] = sky.choices["download"]
    return out


def _visible_flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions if a.help != argparse.SUPPRESS
            for s in a.option_strings if s.startswith("--")}


def _config_keys() -> set[str]:
    names: set[str] = set()

    def walk(cls: type) -> None:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            names.add(f.name)
            if dataclasses.is_dataclass(hints[f.name]):
                walk(hints[f.name])

    walk(AnalysisConfig)
    return names


def test_every_command_spells_the_shared_flags_the_same_way():
    parsers = _subparsers()
    assert set(COMMANDS) <= set(parsers)
    for name in WRITERS:
        flags = _visible_flags(parsers[name])
        assert {"--out", "--json", "--quiet", "--set"} <= flags, (name, flags)
    for name in PLOTTERS:
        assert "--no-plots" in _visible_flags(parsers[name]), name
    for name in RESUMERS:
        assert "--resume" in _visible_flags(parsers[name]), name
    assert {"--json", "--quiet"} <= _visible_flags(parsers["sky download"])
    for name, parser in parsers.items():  # the old spellings are gone from --help
        assert not {"--no-plot", "--plot"} & _visible_flags(parser), name


def test_no_visible_flag_repeats_a_config_key():
    keys = _config_keys()
    bad = []
    for name, parser in _subparsers().items():
        for flag in _visible_flags(parser):
            leaf = flag[2:].replace("-", "_")
            if (leaf in keys or leaf + "s" in keys) and (name, flag) not in NOT_CONFIG_KEYS:
                bad.append(f"{name} {flag}")
    assert not bad, bad


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def _one_deprecation(err: str, old: str, new: str) -> None:
    lines = [ln for ln in err.splitlines() if "deprecated" in ln]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"eorinfer: {old} is deprecated") and new in lines[0], lines[0]


def test_prune_config_flags_are_aliases_of_set(capsys):
    old = ["prune", "--grid", "7", "--strategy", "greedy", "--order", "spiral", "--json"]
    new = ["prune", "--set", "array.size=7", "--set", "prune.strategy=greedy",
           "--set", "prune.order=spiral", "--json"]
    code_old, out_old, err_old = _run(capsys, old)
    code_new, out_new, err_new = _run(capsys, new)
    assert code_old == code_new == 0
    old, new = json.loads(out_old), json.loads(out_new)
    old["info"].pop("time_s"), new["info"].pop("time_s")  # wall time
    assert old == new
    assert json.loads(out_new)["grid"] == 7 and json.loads(out_new)["order"] == "spiral"
    assert "deprecated" not in err_new
    assert err_old.count("is deprecated") == 3
    assert "use --set array.size=7" in err_old and "use --set prune.order=spiral" in err_old


@pytest.mark.slow
def test_no_plot_still_skips_the_figure(tmp_path, capsys):
    for flag, out in (("--no-plot", tmp_path / "old"), ("--no-plots", tmp_path / "new")):
        code, _, err = _run(capsys, ["prune", "--set", "array.size=5", "--out", str(out),
                                     "--json", flag])
        assert code == 0 and (out / "prune.json").is_file()
        assert not (out / "pruning.png").exists()
        if flag == "--no-plot":
            _one_deprecation(err, "--no-plot", "--no-plots")
        else:
            assert "deprecated" not in err


def test_signal_old_set_of_a_parameter_is_param(capsys):
    code_old, out_old, err_old = _run(capsys, ["signal", "--model", "gaussian", "--set", "A=-150",
                                               "--freqs", "50:110:5", "--json"])
    code_new, out_new, err_new = _run(capsys, ["signal", "--set", "signal.model=gaussian",
                                               "--param", "A=-150", "--freqs", "50:110:5",
                                               "--json"])
    assert code_old == code_new == 0
    old, new = json.loads(out_old), json.loads(out_new)
    assert old["params"]["A"] == new["params"]["A"] == -150.0
    assert old["dtb_mk"] == new["dtb_mk"]
    assert min(new["dtb_mk"]) == pytest.approx(-150.0)  # nu0 = 70 MHz is on the 5 MHz grid
    assert "deprecated" not in err_new
    assert "use --param NAME=VALUE" in err_old and "use --set signal.model=gaussian" in err_old


def test_signal_set_reads_the_config_and_param_wins(tmp_path, capsys):
    toml = tmp_path / "s.toml"
    toml.write_text('[signal]\nmodel = "tanh"\nparams = {J0 = 3.0, zJ = 15.0}\n')
    code, out, _ = _run(capsys, ["signal", str(toml), "--param", "J0=7", "--json",
                                 "--freqs", "50:60:5"])
    assert code == 0
    payload = json.loads(out)
    assert payload["model"] == "tanh"
    assert payload["params"]["J0"] == 7.0 and payload["params"]["zJ"] == 15.0


def test_signal_out_writes_json_and_figure_and_old_plot_still_works(tmp_path, capsys):
    out = tmp_path / "sig"
    code, stdout, _ = _run(capsys, ["signal", "--set", "signal.model=gaussian", "--out",
                                    str(out), "--freqs", "50:110:1", "--json"])
    assert code == 0
    body = json.loads((out / "signal.json").read_text())
    assert body["dtb_mk"] == json.loads(stdout)["dtb_mk"]
    assert body["signal"]["model"] == "gaussian" and body["eorinfer_version"]
    assert (out / "signal.png").read_bytes()[:4] == b"\x89PNG"
    code, _, _ = _run(capsys, ["signal", "--set", "signal.model=gaussian", "--out",
                               str(tmp_path / "np"), "--no-plots", "--quiet"])
    assert code == 0 and not (tmp_path / "np" / "signal.png").exists()
    code, _, err = _run(capsys, ["signal", "--set", "signal.model=gaussian", "--plot",
                                 str(tmp_path / "g.png")])
    assert code == 0 and (tmp_path / "g.png").is_file()
    _one_deprecation(err, "--plot", "--out DIR")


@pytest.mark.parametrize("argv, old, new, attr, value", [
    (["fit", "c.toml", "--sampler", "dynesty"], "--sampler", "--set sampler.name=dynesty",
     "sampler", "dynesty"),
    (["fit", "c.toml", "--data", "d.csv"], "--data", "--set data.file=d.csv", "data", "d.csv"),
    (["run", "--data", "d.csv"], "--data", "--set data.file=d.csv", "data", "d.csv"),
    (["compare", "c.toml", "--data", "d.csv"], "--data", "--set data.file=d.csv", "data",
     "d.csv"),
    (["sbc", "c.toml", "--n", "5"], "--n", "--set sbc.n=5", "n", 5),
    (["tolerance", "c.toml", "--no-plot"], "--no-plot", "--no-plots", "no_plots", True),
    (["signal", "--nuisance"], "--nuisance", "--set signal.nuisance=true", "nuisance", True),
])
def test_old_spellings_parse_as_before(capsys, argv, old, new, attr, value):
    args = build_parser(argv[0]).parse_args(argv)
    assert getattr(args, attr) == value
    _one_deprecation(capsys.readouterr().err, old, new)


@pytest.mark.parametrize("argv, needle", [
    (["signal", "--param", "J0"], "--param = 'J0'"),
    (["signal", "--param", "J0=abc"], "--param J0 = 'abc'"),
    (["signal", "--set", "signal.model=nope"], "signal.model = 'nope'"),
    (["signal", "--set", "signal.colour=red"], "signal.colour"),
    (["signal", "--set", "signal.nuisance=3"], "signal.nuisance = 3"),
    (["signal", "--set", "sky.nsid=8"], "sky.nsid"),
    (["prune", "--set", "array.size=abc"], "array.size"),
    (["prune", "--set", "prune"], "--set = 'prune'"),
    (["config", "--set", "sky.spectral_index=x"], "sky.spectral_index"),
])
def test_bad_param_or_set_is_one_line_exit_2(capsys, argv, needle):
    code, out, err = _run(capsys, argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0] and lines[0].startswith(f"eorinfer {argv[0]}: error:")
    assert "Traceback" not in err
