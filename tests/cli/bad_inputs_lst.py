"""Bad-input rows for LST-resolved joint fits (issue #25, item 1; ``likelihood.lst_bins``).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment). K >= 2 bins need K simulated LST bins (``observation.lst_bins = K``) or data
with an ``lst`` dimension; a 24 h spectrum is fitted with K = 0 or 1. ``eorinfer run``,
``sbc`` and ``tolerance`` check it before any stage or simulation.
"""

from __future__ import annotations

from pathlib import Path

SMALL_TOML = ('[beam]\nkind = "gaussian"\n[noise]\neta_max = 1.0\n[sky]\nnside = 8\n'
              '[freqs]\nstep_mhz = 5.0\n[signal]\nmodel = "none"\n[foreground]\ndegree = 3\n'
              '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n')


def _small(tmp: Path) -> None:
    (tmp / "small.toml").write_text(SMALL_TOML)
    rows = [f"{50 + 5 * i} {3000.0 * (1 + i / 10) ** -2.5:.6f} 0.01" for i in range(11)]
    (tmp / "day.txt").write_text("\n".join(rows) + "\n")


SIGNAL_TOML = SMALL_TOML.replace('model = "none"', 'model = "gaussian"\nparams = {A = -150.0, '
                                 'nu0 = 75.0, sigma = 10.0, b = 0.0}') + (
    '[likelihood]\nmarginalise_foreground = true\nlst_bins = 4\n[observation]\nlst_bins = 4\n'
    '[priors]\nA = {dist = "uniform", min = -400.0, max = 0.0}\n'
    'nu0 = {dist = "uniform", min = 55.0, max = 95.0}\n'
    'sigma = {dist = "uniform", min = 3.0, max = 30.0}\nb = {dist = "fixed", value = 0.0}\n')


def _signal(tmp: Path) -> None:
    (tmp / "signal.toml").write_text(SIGNAL_TOML)


def _lst_text(tmp: Path) -> None:
    """small.toml and an LST text file whose second bin's centre is 15 h (12 h needed)."""
    _small(tmp)
    lines = ["# units: lst_h [h], nu_mhz [MHz], t_k [K], sigma_k [K]", "lst_h nu_mhz t_k sigma_k"]
    for centre in (6.0, 15.0):
        lines.append("")
        lines += [f"{centre} {50 + 5 * i} {3000.0 * (1 + i / 10) ** -2.5:.6f} 0.01"
                  for i in range(11)]
    (tmp / "bins.txt").write_text("\n".join(lines) + "\n")


FIT = ["fit", "{tmp}/small.toml", "--out", "{out}", "--no-plots"]

CASES = [
    ("lst-bins-negative", ["config", "--set", "likelihood.lst_bins=-1"],
     "likelihood.lst_bins = -1", None, {}),
    ("lst-noise-unknown", ["config", "--set", "likelihood.lst_noise=hourly"],
     "likelihood.lst_noise = 'hourly'", None, {}),
    # the simulator makes no LST bins (observation.lst_bins = 0): refused before sampling
    ("lst-bins-without-simulated-bins", [*FIT, "--set", "likelihood.lst_bins=4"],
     "likelihood.lst_bins = 4 is not allowed: expected observation.lst_bins = 4", _small, {}),
    # a 24 h spectrum cannot be fitted as 4 LST bins
    ("lst-bins-24h-data-file", [*FIT, "--set", "likelihood.lst_bins=4", "--set",
                                "data.file={tmp}/day.txt"],
     "expected data with 4 LST bins", _small, {}),
    # run, sbc and tolerance simulate the K bins they fit: observation.lst_bins must be K,
    # refused before any stage or simulation
    ("run-lst-bins-without-simulated-bins",
     ["run", "{tmp}/signal.toml", "--out", "{out}", "--set", "observation.lst_bins=2"],
     "expected observation.lst_bins = 4 for eorinfer run", _signal, {}),
    ("sbc-lst-bins-without-simulated-bins",
     ["sbc", "{tmp}/signal.toml", "--out", "{out}", "--set", "observation.lst_bins=0"],
     "expected observation.lst_bins = 4 for eorinfer sbc", _signal, {}),
    ("tolerance-lst-bins-without-simulated-bins",
     ["tolerance", "{tmp}/signal.toml", "--out", "{out}", "--set", "observation.lst_bins=0"],
     "expected observation.lst_bins = 4 for eorinfer tolerance", _signal, {}),
    # the LST text format: K bins of equal width, centres spaced by 24 / K h
    ("lst-text-unequal-bins", [*FIT, "--set", "likelihood.lst_bins=2", "--set",
                               "data.file={tmp}/bins.txt"],
     "bins.txt, line 16: LST bin centre 15 h; 2 bins of equal width need centres", _lst_text,
     {}),
    ("run-lst-bins-fitted-noise",
     ["run", "{tmp}/signal.toml", "--out", "{out}", "--set", "noise.model=fit"],
     "likelihood.lst_bins = 4 is not allowed: expected 0 or 1 with noise.model = 'fit'",
     _signal, {}),
]
