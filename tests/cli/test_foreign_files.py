"""No writing command touches files that are not eorinfer's (issue #21, the data-loss bug).

Two situations, for every command that writes an output folder:

- ``--out`` is a folder of the user's (a home folder, a project folder) holding another
  program's hidden ``.x.tmp`` / ``.y.part`` files, one of them below a symbolic link to another
  folder: the command is refused (exit 2, one line) and every file stays byte for byte;
- ``--out`` is a folder eorinfer made (it carries the ownership mark) in which such files were
  put afterwards, in the folder itself, in a sub-folder eorinfer writes (``fit/``) and below a
  symbolic link named like one (``figures/``): the command runs to the end and every foreign file
  stays.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from eorinfer.cli import main
from eorinfer.utils.outdir import OWNER_MARK

SMALL = ["--set", "sky.nside=8", "--set", "freqs.step_mhz=10.0", "--set", "design.nside=8",
         "--set", "array.size=5"]
TINY_TOML = ('[beam]\nkind = "gaussian"\n[noise]\neta_max = 1.0\n[sky]\nnside = 8\n'
             '[freqs]\nstep_mhz = 5.0\n[signal]\nmodel = "none"\n'
             '[foreground]\ndegree = 3\n'
             '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n'
             # sampled, not marginalised (a file starts from the quick start's marginalisation)
             '[likelihood]\nmarginalise_foreground = false\n')

#: compare and sbc need a model with free parameters and its priors (one free: zJ)
STUDY_TOML = ('[beam]\n'
              'kind = "gaussian"\n'
              '[noise]\n'
              'eta_max = 1.0\n'
              '[signal]\n'
              'model = "tanh"\n'
              '[compare]\n'
              'signal_models = ["none"]\n'
              'degrees = []\n'
              'seeds = [1]\n'
              '[compare.sampler.dynesty]\n'
              'nlive = 30\n'
              '[sbc]\n'
              'n = 2\n'
              'samplers = ["dynesty"]\n'
              '[sampler.dynesty]\n'
              'nlive = 30\n'
              'runs = 1\n'
              '[likelihood]\n'
              'marginalise_foreground = true\n'
              '[priors]\n'
              'J0 = {dist = "fixed", value = 10.0}\n'
              'zJ = {dist = "uniform", min = 14.0, max = 26.0}\n'
              'dzJ = {dist = "fixed", value = 3.0}\n'
              'T0 = {dist = "fixed", value = 1000.0}\n'
              'zT = {dist = "fixed", value = 8.0}\n'
              'dzT = {dist = "fixed", value = 4.0}\n'
              'x0 = {dist = "fixed", value = 1.0}\n'
              'zx = {dist = "fixed", value = 10.0}\n'
              'dzx = {dist = "fixed", value = 2.0}\n'
              '[priors.foreground]\n'
              'dist = "auto_foreground"\n'
              'width = 1000.0\n'
              '[sky]\n'
              'nside = 8\n'
              '[freqs]\n'
              'step_mhz = 5.0\n')


class _FitFolder(str):
    """``export``'s RUN: formatted like the other arguments, it writes a small fit folder (one
    emcee result) beside the tiny configuration and gives its path."""

    def format(self, cfg: Path) -> str:  # type: ignore[override]
        import numpy as np

        from eorinfer.products.result import Result
        from eorinfer.products.result_io import write_result

        x = np.random.default_rng(0).standard_normal((40, 2))
        res = Result(samples=x, weights=np.full(40, 0.025), log_likelihood=np.zeros(40),
                     log_prior=np.zeros(40), param_names=("a0", "a1"), sampler="emcee",
                     n_chains=4)
        write_result(res, Path(cfg).parent / "run_fit" / "emcee.nc")
        return str(Path(cfg).parent / "run_fit")


#: command name -> argument list (``{cfg}``: the tiny configuration)
COMMANDS = {
    "simulate": ["simulate", *SMALL, "--set", "beam.kind=gaussian", "--no-plots"],
    "design": ["design", *SMALL, "--no-plots"],
    "prune": ["prune", "--set", "array.size=5"],
    "signal": ["signal", "--no-plots"],
    "fit": ["fit", "{cfg}", "--no-plots"],
    "run": ["run", *SMALL, "--set", "freqs.step_mhz=5.0", "--no-plots"],
    "compare": ["compare", "{study}"],
    "sbc": ["sbc", "{study}", "--no-plots"],
    "tolerance": ["tolerance", "{cfg}", "--no-plots"],
    "export": ["export", _FitFolder("{cfg}"), "--to", "csv"],
}
#: the commands fast enough to run to the end in the default suite
FAST = ("simulate", "signal")


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _plant(folder: Path, elsewhere: Path) -> dict[Path, str]:
    """Another program's temporary files in ``folder``, in ``folder/fit`` and behind a link."""
    (elsewhere / "thesis").mkdir(parents=True)
    (folder / "fit").mkdir(parents=True, exist_ok=True)
    files = [folder / ".ubuntu.iso.part", folder / ".chapter3.tex.tmp", folder / "fit" / ".x.tmp",
             folder / ".design.abc123.tmp.nc", elsewhere / ".y.part",
             elsewhere / "thesis" / ".chapter3.tex.tmp"]
    for i, p in enumerate(files):
        p.write_text(f"another program's file {i}\n")
    (folder / "figures").symlink_to(elsewhere, target_is_directory=True)
    return {p: _digest(p) for p in files}


def _argv(command: str, out: Path, work: Path) -> list[str]:
    (work / "tiny.toml").write_text(TINY_TOML)
    (work / "study.toml").write_text(STUDY_TOML)
    args = [a.format(cfg=work / "tiny.toml") if isinstance(a, _FitFolder)
            else a.format(cfg=work / "tiny.toml", study=work / "study.toml")
            for a in COMMANDS[command]]
    return args + ["--out", str(out), "--quiet"]


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_user_folder_is_refused_and_nothing_in_it_changes(command, tmp_path, monkeypatch,
                                                            capsys):
    monkeypatch.chdir(tmp_path)
    home = tmp_path / "myhome"
    (home / "projects").mkdir(parents=True)
    planted = _plant(home / "projects", tmp_path / "elsewhere")
    (home / "notes.txt").write_text("mine\n")
    before = sorted(str(p) for p in home.rglob("*"))
    assert main(_argv(command, home, tmp_path)) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if "error:" in ln] == [
        next(ln for ln in err.splitlines()
             if "is not empty and holds no eorinfer run or products" in ln)]
    assert sorted(str(p) for p in home.rglob("*")) == before
    assert all(_digest(p) == d for p, d in planted.items())


def _in_an_eorinfer_folder(command: str, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / OWNER_MARK).write_text("made by eorinfer\n")  # as claim_outdir leaves it
    planted = _plant(out, tmp_path / "elsewhere")
    assert main(_argv(command, out, tmp_path)) == 0
    assert all(p.is_file() and _digest(p) == d for p, d in planted.items())
    assert (out / "figures").is_symlink()


@pytest.mark.parametrize("command", FAST)
def test_foreign_files_in_an_eorinfer_folder_survive_the_command(command, tmp_path,
                                                                 monkeypatch):
    _in_an_eorinfer_folder(command, tmp_path, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("command", [c for c in COMMANDS if c not in FAST])
def test_foreign_files_in_an_eorinfer_folder_survive_every_command(command, tmp_path,
                                                                   monkeypatch):
    _in_an_eorinfer_folder(command, tmp_path, monkeypatch)


@pytest.mark.parametrize("where", ["/", "~", "."])
def test_out_at_the_top_of_a_tree_is_refused_without_walking_it(where, tmp_path, monkeypatch,
                                                                capsys):
    home = tmp_path / "home"
    (home / "projects").mkdir(parents=True)
    part = home / "projects" / ".ubuntu.iso.part"
    part.write_text("x")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(home)
    out = str(Path(where).expanduser())
    assert main(["simulate", *SMALL, "--out", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds no eorinfer run or products" in err and "Traceback" not in err
    assert part.read_text() == "x"
