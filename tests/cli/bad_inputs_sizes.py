"""Bad-input rows of issue #21: oversized work, and input files that contradict the configuration.

Collected by ``tests/cli/test_bad_inputs.py`` (same row shape: id, argv, message fragment,
set-up, environment). Every size row runs with ``EORINFER_MAX_MEMORY_GB`` empty, i.e. no
budget from the environment: the refusal comes from the memory the machine has. Each asks for
terabytes at least, so it is refused on any machine. The time and memory limits of the
refusals (20 s, 1 GB) are checked with the same rows in a subprocess by
``tests/pipeline/test_preflight_knobs.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

NO_CAP = {"EORINFER_MAX_MEMORY_GB": ""}  # empty: no budget from the environment

STATION_TOML = (
    '[beam]\nkind = "station"\nelement = "gaussian"\n[array]\nsize = 5\n'
    '[design]\nnside = 8\ntheta_b_deg = 30.0\n[sky]\nnside = 8\n[freqs]\nstep_mhz = 5.0\n'
    '[signal]\nmodel = "none"\n[foreground]\ndegree = 3\n'
    '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n')


def station_toml(tmp: Path) -> None:
    """A 5 x 5 station on 13 channels (50-110 MHz in 5 MHz steps)."""
    (tmp / "station.toml").write_text(STATION_TOML)


def design7(tmp: Path) -> None:
    """``d7.nc``: a 7 x 7 grid design (49 antennas) on the 13 channels of station.toml."""
    from eorinfer.design.baselines import grid_indices
    from eorinfer.products.design import DesignProduct, write_design

    station_toml(tmp)
    p, q = grid_indices(7)
    freq = 50.0 + 5.0 * np.arange(13)
    w = np.exp(-(p ** 2 + q ** 2)[None, :] / (4.0 + freq[:, None] / 50.0))
    write_design(DesignProduct(freq_mhz=freq, weights=w, x_m=1.5 * p, y_m=1.5 * q,
                               kept=np.ones(49, bool), eta_max=np.full(13, np.nan), p=p, q=q,
                               layout="grid", size=7, spacing_m=1.5), tmp / "d7.nc")


def truncated_design(tmp: Path) -> None:
    """``trunc.nc``: the first 3000 bytes of a valid design.nc."""
    design7(tmp)
    (tmp / "trunc.nc").write_bytes((tmp / "d7.nc").read_bytes()[:3000])


def design_of_positions(tmp: Path) -> None:
    """``dfile.nc``: a design for 9 antennas of ``pos_a.txt``; ``pos_b.txt`` moves one."""
    from eorinfer.products.design import DesignProduct, write_design

    station_toml(tmp)
    xy = np.array([[i * 2.0, j * 2.0] for i in range(-1, 2) for j in range(-1, 2)])
    np.savetxt(tmp / "pos_a.txt", xy, fmt="%g")
    moved = xy.copy()
    moved[0, 0] -= 0.5
    np.savetxt(tmp / "pos_b.txt", moved, fmt="%g")
    freq = 50.0 + 5.0 * np.arange(13)
    write_design(DesignProduct(freq_mhz=freq, weights=np.ones((13, 9)), x_m=xy[:, 0],
                               y_m=xy[:, 1], kept=np.ones(9, bool), eta_max=np.full(13, np.nan),
                               layout="file"), tmp / "dfile.nc")


def positions_100k(tmp: Path) -> None:
    """A positions file of 100 000 antennas (a 1 m lattice)."""
    k = np.arange(100_000)
    np.savetxt(tmp / "pos.txt", np.column_stack([k % 317, k // 317]).astype(float), fmt="%g")


def beam_fits_8192(tmp: Path) -> None:
    """A FITS header announcing an nside 8192 beam cube (no data needed: never read)."""
    cards = ["SIMPLE  =                    T", "BITPIX  =                    8",
             "NAXIS   =                    0", "NSIDE   =                 8192", "END"]
    (tmp / "beam.fits").write_bytes("".join(c.ljust(80) for c in cards).ljust(2880).encode())


D7 = ["--set", "design.file={tmp}/d7.nc"]
ST = "{tmp}/station.toml"

# (id, argv, message fragment, setup, environment)
CASES = [
    # --- channels
    ("run-step-1e-7", ["run", "--set", "freqs.step_mhz=1e-7", "--out", "{out}"],
     "raise freqs.step_mhz (now 1e-07", None, NO_CAP),
    ("simulate-step-1e-7", ["simulate", "--set", "freqs.step_mhz=1e-7", "--out", "{out}"],
     "raise freqs.step_mhz (now 1e-07", None, NO_CAP),
    # --- pixels: design, sky and beam nside
    ("design-nside-2048-size-3", ["design", "--set", "design.nside=2048", "--set",
                                  "array.size=3", "--out", "{out}"],
     "lower design.nside (now 2048)", None, NO_CAP),
    ("run-design-nside-8192", ["run", "--set", "design.nside=8192", "--out", "{out}"],
     "lower design.nside (now 8192)", None, NO_CAP),
    ("simulate-sky-nside-8192", ["simulate", "--set", "sky.nside=8192", "--out", "{out}"],
     "lower sky.nside (now 8192)", None, NO_CAP),
    ("simulate-beam-nside-8192", ["simulate", "--set", "beam.kind=file", "--set",
                                  "beam.file={tmp}/beam.fits", "--set", "freqs.step_mhz=0.01",
                                  "--out", "{out}"],
     "lower the nside of beam.file (now 8192)", beam_fits_8192, NO_CAP),
    # --- antennas
    ("run-array-301", ["run", "--set", "array.size=301", "--out", "{out}"],
     "lower array.size (now 301)", None, NO_CAP),
    ("design-array-301", ["design", "--set", "array.size=301", "--out", "{out}"],
     "lower array.size (now 301)", None, NO_CAP),
    ("design-positions-100k", ["design", "--set", "array.layout=file", "--set",
                               "array.positions_file={tmp}/pos.txt", "--out", "{out}"],
     "lower the antennas of array.positions_file (now 100000)", positions_100k, NO_CAP),
    # --- LST bins
    ("simulate-lst-bins-1e9", ["simulate", "--set", "observation.lst_bins=1000000000",
                               "--out", "{out}"],
     "lower observation.lst_bins (now 1000000000)", None, NO_CAP),
    ("design-noise-lst-bins-1e8", ["design", "--set", "design.noise_lst_bins=100000000",
                                   "--out", "{out}"],
     "lower design.noise_lst_bins (now 100000000)", None, NO_CAP),
    # --- live points, walkers, referee draws
    ("run-nlive-1e10", ["run", "--set", "sampler.dynesty.nlive=10000000000", "--out", "{out}"],
     "lower sampler.dynesty.nlive (now 10000000000)", None, NO_CAP),
    ("run-walkers-1e9", ["run", "--set", "sampler.emcee.walkers=1000000000", "--out", "{out}"],
     "lower sampler.emcee.walkers (now 1000000000)", None, NO_CAP),
    ("fit-steps-1e10", ["fit", ST, "--set", "sampler.emcee.steps=10000000000", "--out",
                        "{out}"], "lower sampler.emcee.steps (now 10000000000)", station_toml,
     NO_CAP),
    ("run-referee-draws-1e12", ["run", "--set", "sampler.referee.run=true", "--set",
                                "sampler.referee.draws=1000000000000", "--out", "{out}"],
     "lower sampler.referee.draws (now 1000000000000)", None, NO_CAP),
    # --- studies
    ("sbc-n-1e11", ["sbc", ST, "--set", "sbc.n=100000000000", "--out", "{out}"],
     "lower sbc.n (now 100000000000)", station_toml, NO_CAP),
    ("compare-nlive-1e10", ["compare", ST, "--set",
                            "compare.sampler.dynesty.nlive=10000000000",
                            "--out", "{out}"],
     "lower compare.sampler.dynesty.nlive (now 10000000000)", station_toml, NO_CAP),
    ("tolerance-draws-1e10", ["tolerance", ST, "--set", "tolerance.n_draws=10000000000",
                              "--out", "{out}"],
     "lower tolerance.n_draws (now 10000000000)", station_toml, NO_CAP),
    # --- a design.file for another array or other channels
    ("simulate-design-file-other-size", ["simulate", ST, *D7, "--out", "{out}"],
     "its array.size is 7, the configuration's array.size = 5", design7, {}),
    ("fit-design-file-other-size", ["fit", ST, *D7, "--out", "{out}"],
     "its array.size is 7, the configuration's array.size = 5", design7, {}),
    ("simulate-design-file-other-layout", ["simulate", ST, *D7, "--set", "array.size=7",
                                           "--set", "array.layout=grid_free", "--out", "{out}"],
     "its array.layout is 'grid', the configuration's array.layout = 'grid_free'", design7,
     {}),
    ("simulate-design-file-other-band", ["simulate", ST, *D7, "--set", "array.size=7",
                                         "--set", "freqs.stop_mhz=100", "--out", "{out}"],
     "its freqs.start_mhz / stop_mhz is 50 / 110 MHz, the configuration's freqs.start_mhz / "
     "stop_mhz = 50 / 100 MHz", design7, {}),
    ("simulate-design-file-other-channels", ["simulate", ST, *D7, "--set", "array.size=7",
                                             "--set", "freqs.step_mhz=10", "--out", "{out}"],
     "its freqs.step_mhz is 5 (13 channels), the configuration's freqs.step_mhz = 10 "
     "(7 channels)", design7, {}),
    ("simulate-design-file-other-positions", [
        "simulate", ST, "--set", "design.file={tmp}/dfile.nc", "--set", "array.layout=file",
        "--set", "array.positions_file={tmp}/pos_b.txt", "--out", "{out}"],
     "its 9 antennas are not those of the configuration's array.positions_file",
     design_of_positions, {}),
    ("prune-design-file-other-size", ["prune", ST, *D7], "its array.size is 7, the "
     "configuration's array.size = 5", design7, {}),
    ("prune-design-file-truncated", ["prune", ST, "--set", "design.file={tmp}/trunc.nc"],
     "is not a readable netCDF file", truncated_design, {}),
]
