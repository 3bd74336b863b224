"""One spelling per flag: the shared flags on every command, no config key repeated as a flag,
the spellings removed in 0.2.0 refused in one line naming their replacement, no file meaning
the quick start, and bad overrides refused in one line."""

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


def test_prune_settings_are_config_keys(capsys):
    code, out, err = _run(capsys, ["prune", "--set", "array.size=7", "--set",
                                   "prune.strategy=greedy", "--set", "prune.order=spiral",
                                   "--json"])
    assert code == 0 and err == ""
    payload = json.loads(out)
    assert (payload["grid"], payload["strategy"], payload["order"]) == (7, "greedy", "spiral")
    assert payload["coverage_ok"] and payload["n"] < 49


#: every spelling removed in 0.2.0 (CHANGELOG "Removed") and the line it now gets
REMOVED = [
    (["signal", "--plot", "x.png"], "--plot", "--out DIR (writes DIR/signal.png)"),
    (["signal", "--model", "gaussian"], "--model gaussian", "--set signal.model=gaussian"),
    (["signal", "--convention=consistent"], "--convention consistent",
     "--set signal.convention=consistent"),
    (["signal", "--parameterisation", "xi"], "--parameterisation xi",
     "--set signal.parameterisation=xi"),
    (["signal", "--hmf", "PS"], "--hmf PS", "--set signal.hmf_model=PS"),
    (["signal", "--nuisance"], "--nuisance", "--set signal.nuisance=true"),
    (["signal", "--set", "A=-150"], "--set A=-150 for a model parameter", "--param A=-150"),
    (["signal", "--set", "signal.model=tanh", "--set", "J0"], "--set J0 for a model parameter",
     "--param NAME=VALUE"),
    (["prune", "--grid", "7"], "--grid 7", "--set array.size=7"),
    (["prune", "--grid"], "--grid", "--set array.size=S"),
    (["prune", "--strategy", "budget"], "--strategy budget", "--set prune.strategy=budget"),
    (["prune", "--order", "spiral"], "--order spiral", "--set prune.order=spiral"),
    (["prune", "--budget", "14"], "--budget 14", "--set prune.budget=14"),
    (["prune", "--seed", "3"], "--seed 3", "--set prune.seed=3"),
    (["prune", "--attempts", "0"], "--attempts 0", "--set prune.search_attempts=0"),
    (["prune", "--iterations", "200"], "--iterations 200", "--set prune.search_iterations=200"),
    (["fit", "c.toml", "--sampler", "dynesty"], "--sampler dynesty",
     "--set sampler.name=dynesty"),
    (["fit", "c.toml", "--data", "d.csv"], "--data d.csv", "--set data.file=d.csv"),
    (["run", "--data=d.csv"], "--data d.csv", "--set data.file=d.csv"),
    (["compare", "c.toml", "--data", "d.csv"], "--data d.csv", "--set data.file=d.csv"),
    (["sbc", "c.toml", "--n", "5"], "--n 5", "--set sbc.n=5"),
    *[([name, "--no-plot"], "--no-plot", "--no-plots") for name in PLOTTERS],
]


@pytest.mark.parametrize("argv, old, new", REMOVED, ids=[" ".join(r[0]) for r in REMOVED])
def test_removed_spelling_is_one_line_naming_its_replacement(capsys, argv, old, new):
    """Exit 2 and one line saying what to type now, before anything is read (``c.toml`` does
    not exist) and never argparse's "unrecognized arguments" or an abbreviation it accepts
    (``--no-plot`` and ``--n`` are prefixes of ``--no-plots``)."""
    code, out, err = _run(capsys, argv)
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [
        f"eorinfer {argv[0]}: error: {old} was removed in 0.2.0; use {new}"], err


def test_removed_spellings_are_hidden_everywhere_and_ignored_after_a_double_dash():
    from eorinfer.cli.common import REMOVED_FLAGS, refuse_removed_flags

    parsers = _subparsers()
    for name, flags in REMOVED_FLAGS.items():
        assert not set(flags) & {s for a in parsers[name]._actions for s in a.option_strings}
    refuse_removed_flags("fit", ["--", "--data"])  # an operand after "--", not an option
    refuse_removed_flags("config", ["--data", "x"])  # config never had it: argparse says so


def test_changelog_lists_every_removed_spelling():
    import re
    from pathlib import Path

    from eorinfer.cli.common import REMOVED_FLAGS

    text = (Path(__file__).parents[2] / "CHANGELOG.md").read_text(encoding="utf-8")
    block = text[text.index("Command-line spellings"):text.index("Configuration keys:")]
    for command, flags in REMOVED_FLAGS.items():
        for flag, use in flags.items():
            assert re.search(re.escape(flag) + r"(?![\w-])", block), (command, flag)
            new = use.split()[1].split("=")[0] if use.startswith("--set ") else use.split()[0]
            assert new.rpartition(".")[2] in block, (flag, use)  # and what replaced it


def test_every_command_without_a_file_runs_what_config_prints(capsys):
    """No CONFIG is the quick start, for every command that takes one (fit included, which
    used to require a file), and it is exactly what ``eorinfer config`` prints."""
    import tomllib

    from eorinfer.cli.common import config_from_args
    from eorinfer.config import config_to_dict
    from eorinfer.pipeline.defaults import default_config

    assert main(["config"]) == 0
    printed = tomllib.loads(capsys.readouterr().out)
    quick = config_to_dict(default_config())
    assert printed == quick
    takers = [n for n, p in _subparsers().items()
              if any(a.dest == "config" for a in p._actions)]
    assert set(takers) == set(COMMANDS) - {"sky", "export"}
    for name in takers:
        args = build_parser(name).parse_args([name])
        assert args.config is None, name
        assert config_to_dict(config_from_args(args)) == quick, name
    over = ["--set", "array.size=5", "--set", "sampler.name=dynesty"]
    args = build_parser("fit").parse_args(["fit", *over])
    assert config_to_dict(config_from_args(args)) == config_to_dict(
        default_config(["array.size=5", "sampler.name=dynesty"]))
    # the quick start, not the library defaults of the configuration classes
    assert (quick["array"]["size"], quick["likelihood"]["marginalise_foreground"]) == (7, True)


def test_simulate_without_a_file_records_the_quick_start(tmp_path, capsys):
    from eorinfer.config import config_to_dict, read_config_complete
    from eorinfer.pipeline.defaults import default_config

    sets = ["beam.kind=gaussian", "sky.nside=8", "freqs.step_mhz=10.0"]
    argv = ["simulate", "--out", str(tmp_path / "s"), "--no-plots", "--json"]
    code, _, _ = _run(capsys, [*argv, *(a for s in sets for a in ("--set", s))])
    assert code == 0
    cfg, _ = read_config_complete(tmp_path / "s" / "config_complete.toml")
    assert config_to_dict(cfg) == config_to_dict(default_config(sets))


def test_prune_without_a_file_prunes_the_quick_start_grid(capsys):
    from eorinfer.pipeline.defaults import default_config

    code, out, _ = _run(capsys, ["prune", "--json"])
    assert code == 0
    payload = json.loads(out)
    quick = default_config()
    assert payload["grid"] == quick.array.size == 7
    assert payload["strategy"] == quick.prune.strategy == "greedy"


def test_config_shows_the_injected_signal_parameters(tmp_path, capsys):
    import tomllib

    from eorinfer.config import config_to_dict, load_config
    from eorinfer.pipeline.defaults import default_config
    from eorinfer.signal import get_signal_model

    assert main(["config", "--set", "signal.params.J0=5"]) == 0
    text = capsys.readouterr().out
    block = text[text.index("[signal.params]\n"):].split("\n\n")[0].splitlines()
    tanh = get_signal_model("tanh")
    theta = dict(zip(tanh.param_names, tanh.theta_from({"J0": 5.0}), strict=True))
    assert block[1] == "J0 = 5.0"
    assert block[2].startswith("# not set here: the tanh model's defaults")
    shown = {ln[2:].split(" = ")[0]: float(ln.split(" = ")[1].split()[0]) for ln in block[3:]}
    assert shown == {k: v for k, v in theta.items() if k != "J0"}
    assert "# T0 = 1000.0  # K" in block
    # comments only: the printed file is the same configuration
    assert tomllib.loads(text) == config_to_dict(default_config(["signal.params.J0=5"]))
    again = tmp_path / "printed.toml"
    again.write_text(text)
    assert config_to_dict(load_config(again)) == {
        **config_to_dict(default_config(["signal.params.J0=5"])), "source": str(again)}


def test_signal_set_reads_the_config_and_param_wins(tmp_path, capsys):
    toml = tmp_path / "s.toml"
    toml.write_text('[signal]\nmodel = "tanh"\nparams = {J0 = 3.0, zJ = 15.0}\n')
    code, out, _ = _run(capsys, ["signal", str(toml), "--param", "J0=7", "--json",
                                 "--freqs", "50:60:5"])
    assert code == 0
    payload = json.loads(out)
    assert payload["model"] == "tanh"
    assert payload["params"]["J0"] == 7.0 and payload["params"]["zJ"] == 15.0


def test_signal_out_writes_json_and_figure(tmp_path, capsys):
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
