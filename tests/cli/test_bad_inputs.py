"""The bad-input table: every case is one line, exit status 2, no traceback, nothing written.

Each case gives the command line (``{tmp}`` is the test's folder, the working directory of the
call; ``{out}`` the output folder), a fragment the one-line message must contain, and an
optional set-up step. After the call, nothing outside ``{out}`` may have changed, and files
that existed inside it before must be unchanged (a refused command damages nothing).

New inputs extend :data:`CASES`, here or in a topic module ``tests/cli/bad_inputs_<topic>.py``
beside this file whose own ``CASES`` list (same row shape) is appended below.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from eorinfer.cli import main

# a few seconds of work at most, should a check fail to refuse
SMALL = ["--set", "sky.nside=8", "--set", "freqs.step_mhz=10.0", "--set", "design.nside=8",
         "--set", "array.size=5"]
TINY_TOML = ('[beam]\nkind = "gaussian"\n[noise]\neta_max = 1.0\n[sky]\nnside = 8\n'
             '[freqs]\nstep_mhz = 10.0\n[signal]\nmodel = "none"\n'
             '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n')


def _run_folder(tmp: Path) -> None:
    """A folder that holds a finished-looking `eorinfer run` (config_complete + ledger)."""
    from eorinfer.config import write_config_complete
    from eorinfer.pipeline.defaults import default_config

    out = tmp / "out"
    write_config_complete(default_config(), out, {"command": "eorinfer run", "run_hash": "x"})
    (out / "stages.json").write_text('{"format_version": 2, "stages": []}\n')


def _other_fit_folder(tmp: Path) -> None:
    """A fit folder made with another configuration (another noise seed)."""
    from eorinfer.config import load_config, write_config_complete

    cfg = load_config(tmp / "station.toml", ["noise.seed=99"])
    write_config_complete(cfg, tmp / "out", {"command": "fit"})


def _station_toml(tmp: Path) -> None:
    (tmp / "station.toml").write_text(
        '[beam]\nkind = "station"\nelement = "gaussian"\n[array]\nsize = 5\n'
        '[design]\nnside = 8\ntheta_b_deg = 30.0\n[sky]\nnside = 8\n[freqs]\nstep_mhz = 5.0\n'
        '[signal]\nmodel = "none"\n'
        '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n')


def _write(name: str, data: bytes):
    def setup(tmp: Path) -> None:
        (tmp / name).write_bytes(data)
    return setup


def _six_channels(tmp: Path) -> None:
    (tmp / "tiny.toml").write_text(TINY_TOML)
    rows = [f"{50 + 10 * i} {3000.0 * (1 + i) ** -2.5} 0.01" for i in range(6)]
    (tmp / "six.txt").write_text("\n".join(rows) + "\n")


def _file_out(tmp: Path) -> None:
    (tmp / "out").write_text("not a folder\n")


def _readonly_out(tmp: Path) -> None:
    (tmp / "out").mkdir()
    os.chmod(tmp / "out", 0o500)


def _both(*steps):
    def setup(tmp: Path) -> None:
        for s in steps:
            s(tmp)
    return setup


LIMITED = {"EORINFER_MAX_MEMORY_GB": "8"}

# (id, argv, message fragment, setup, environment)
CASES = [
    # --- output folders
    ("simulate-into-run-folder", ["simulate", "--out", "{out}", *SMALL],
     "holds the products of `eorinfer run`", _run_folder, {}),
    ("fit-into-run-folder", ["fit", "{tmp}/station.toml", "--out", "{out}"],
     "holds the products of `eorinfer run`", _both(_station_toml, _run_folder), {}),
    ("design-into-run-folder", ["design", "--out", "{out}", *SMALL],
     "holds the products of `eorinfer run`", _run_folder, {}),
    ("out-is-a-file", ["simulate", "--out", "{out}", *SMALL], "is a file, not a folder",
     _file_out, {}),
    ("out-below-a-file", ["run", "--out", "{out}/sub", "--set", "freqs.step_mhz=5.0"],
     "is a file", _file_out, {}),
    ("out-impossible", ["design", "--out", "/proc/eorinfer-no/such", *SMALL],
     "cannot be made", None, {}),
    ("fit-other-configuration", ["fit", "{tmp}/station.toml", "--out", "{out}"],
     "the same configuration as this run", _both(_station_toml, _other_fit_folder), {}),
    ("name-dotdot", ["run", "--set", "name=../../x"], "name = '../../x'", None, {}),
    ("name-absolute", ["simulate", "--set", "name=/tmp/x"], "a plain folder name", None, {}),
    ("name-empty", ["run", "--set", 'name=""'], "name = ''", None, {}),
    ("name-slash", ["config", "--set", "name=a/b"], "no '/'", None, {}),
    # --- configuration
    ("nside-not-power-of-2", ["config", "--set", "sky.nside=33"], "power of 2", None, {}),
    ("design-nside-not-power-of-2", ["run", "--set", "design.nside=24"],
     "design.nside = 24", None, {}),
    ("non-utf8-config", ["config", "{tmp}/bad.toml"], "not UTF-8",
     _write("bad.toml", b"name = \"\xff\xfe\"\n"), {}),
    ("non-toml-config", ["run", "{tmp}/bad.toml"], "not valid TOML",
     _write("bad.toml", b"this is not = = toml\n"), {}),
    ("config-is-a-folder", ["config", "{tmp}"], "does not exist", None, {}),
    ("stop-inf", ["config", "--set", "freqs.stop_mhz=inf"], "finite number", None, {}),
    ("start-nan", ["simulate", "--set", "freqs.start_mhz=nan"], "finite number", None, {}),
    ("theta-b-200", ["run", "--set", "design.theta_b_deg=200"], "< 90 deg", None, {}),
    ("beam-theta-b-90", ["simulate", "--set", "beam.theta_b_deg=90"], "< 90 deg", None, {}),
    ("walkers-3", ["run", "--set", "sampler.emcee.walkers=3"], "at least 2 x ndim = 8",
     None, {}),
    ("prior-min-only", ["config", "{tmp}/tiny.toml", "--set", "priors.J0.min=60"],
     "priors.J0.max = None is not allowed: expected a value: a uniform prior needs both min "
     "and max (only min = 60 was given", _six_channels, {}),
    ("prior-min-above-max", ["config", "--set", "priors.J0.min=60"],
     "priors.J0.min = 60.0 is not allowed: expected a value < max = 50", None, {}),
    ("six-channels-degree-7", ["fit", "{tmp}/tiny.toml", "--set", "data.file={tmp}/six.txt",
                               "--out", "{out}"], "6 channels are too few for degree 7",
     _six_channels, {}),
    ("few-channels-config", ["run", "--set", "freqs.step_mhz=20.0"],
     "4 channels are too few for degree 7", None, {}),
    # --- oversized work
    ("design-nside-2048", ["run", "--set", "design.nside=2048"],
     "lower design.nside (now 2048)", None, LIMITED),
    ("array-301", ["design", "--set", "array.size=301", "--out", "{out}"],
     "array.size (now 301)", None, LIMITED),
    ("sky-nside-4096", ["simulate", "--set", "sky.nside=4096", "--out", "{out}"],
     "lower sky.nside (now 4096)", None, LIMITED),
    # --- downloads
    ("url-dotdot", ["sky", "download", "--url", "http://127.0.0.1:9/sub/..", "--cache",
                    "{out}"], "plain file name", None, {}),
    ("url-file-refused", ["sky", "download", "--url", "file:///etc/hostname", "--cache",
                          "{out}"], "--allow-file-url", None, {}),
    ("url-file-not-fits", ["sky", "download", "--allow-file-url", "--url",
                           "file://{tmp}/notes.fits", "--cache", "{out}"],
     "not a readable FITS file", _write("notes.fits", b"plain text, not FITS\n"), {}),
    ("url-ftp", ["sky", "download", "--url", "ftp://host/map.fits", "--cache", "{out}"],
     "https:// URL", None, {}),
]


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif p.is_dir():
            out[str(p.relative_to(root)) + "/"] = "dir"
    return out


def _topic_cases() -> list[tuple]:
    """The rows of every ``bad_inputs_<topic>.py`` beside this file, in file-name order."""
    import importlib.util

    rows: list[tuple] = []
    for path in sorted(Path(__file__).parent.glob("bad_inputs_*.py")):
        spec = importlib.util.spec_from_file_location(f"_bad_inputs_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rows.extend(module.CASES)
    return rows


CASES += _topic_cases()


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(case, tmp_path, monkeypatch, capsys):
    name, argv, fragment, setup, env = case
    if name == "out-readonly" and os.geteuid() == 0:
        pytest.skip("root writes read-only folders")
    work = tmp_path / "w"
    work.mkdir()
    monkeypatch.chdir(work)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    if setup is not None:
        setup(work)
    before = _snapshot(work)
    args = [a.format(tmp=work, out=work / "out") for a in argv]
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
    assert len(lines) == 1, err
    assert fragment in lines[0], err
    after = _snapshot(work)
    changed = {k for k in before if before[k] != after.get(k)}  # damaged or removed
    changed |= {k for k in after if k not in before and not k.startswith("out/")}
    assert not changed, f"files changed by a refused command: {sorted(changed)}"
    leftovers = [k for k in after if k not in before and not k.endswith("/")]
    assert not leftovers, f"a refused command left files in its output folder: {leftovers}"


def test_read_only_out_is_refused(tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("running as root: a read-only folder is writable for root")
    _readonly_out(tmp_path)
    try:
        assert main(["simulate", "--out", str(tmp_path / "out"), *SMALL]) == 2
        assert "is not writable" in capsys.readouterr().err
        assert main(["run", "--out", str(tmp_path / "out" / "sub"), *SMALL]) == 2
        assert "cannot be made" in capsys.readouterr().err
    finally:
        os.chmod(tmp_path / "out", 0o700)


def test_prior_excluding_the_truth_is_a_warning(capsys):
    from eorinfer.pipeline.checks import check_sampling
    from eorinfer.pipeline.defaults import default_config

    cfg = default_config(["priors.J0.min=60", "priors.J0.max=70"])
    warnings = check_sampling(cfg)
    assert len(warnings) == 1 and "excludes the injected value J0 = 10" in warnings[0]
    assert "excludes the injected value" in capsys.readouterr().err
    assert check_sampling(default_config()) == []


def test_config_without_a_file_prints_the_default_run(capsys):
    import tomllib

    from eorinfer.config import config_to_dict
    from eorinfer.pipeline.defaults import default_config

    assert main(["config"]) == 0
    printed = tomllib.loads(capsys.readouterr().out)
    assert printed == config_to_dict(default_config())
    assert printed["beam"]["kind"] == "station" and printed["array"]["size"] == 7
