"""Bad-input rows for data files as people write them (issue #21, item 5).

Collected by ``tests/cli/test_bad_inputs.py`` (same row shape: id, argv, message fragment,
set-up, environment). Each message is one line that names the separator and decimal mark
the table was read with, shows plain numbers and folds astropy's warnings in.
"""

from __future__ import annotations

from pathlib import Path

FIT_TOML = ('[noise]\nmodel = "fit"\n[signal]\nmodel = "none"\n[foreground]\n'
            'model = "linlog"\ndegree = 2\n')


def _data(text: str):
    def setup(tmp: Path) -> None:
        (tmp / "fit.toml").write_text(FIT_TOML)
        (tmp / "spec.txt").write_text(text)
    return setup


def _bad_fits(tmp: Path) -> None:
    """A HEALPix map whose NAXIS2 card is unparsable (astropy warns, then finds no table)."""
    import healpy as hp
    import numpy as np

    good = tmp / "good.fits"
    hp.write_map(str(good), np.arange(192, dtype=float), dtype=np.float64)
    raw = bytearray(good.read_bytes())
    good.unlink()
    i = raw.find(b"NAXIS2  =")
    raw[i:i + 80] = b"NAXIS2  =              garbage / rows".ljust(80)
    (tmp / "bad.fits").write_bytes(bytes(raw))


FIT = ["fit", "{tmp}/fit.toml", "--set", "data.file={tmp}/spec.txt", "--out", "{out}"]
ROWS8 = "".join(f"{50 + i},{4 - i / 10:.1f},0.01\n" for i in range(8))

CASES = [
    ("data-decimal-commas-in-csv", FIT,
     "columns separated by ','); if the numbers use decimal commas, separate the columns "
     "with ';' or tabs",
     _data("freq_mhz,t_k,sigma_k\n" + "".join(f"{50 + i},5,{1234 - i},5,0,02\n"
                                               for i in range(8))), {}),
    ("data-mixed-decimal-marks", FIT, "the table mixes decimal points and decimal commas",
     _data("freq_mhz;t_k;sigma_k\n" + "".join(f"{50 + i},5;{1234 - i},5;0,02\n"
                                               for i in range(7)) + "58,5;1226.5;0,02\n"), {}),
    ("data-semicolon-no-t-column", FIT,
     "no t column among freq, brightness (columns separated by ';')",
     _data("freq;brightness\n" + "".join(f"{50 + i};{100 - i}\n" for i in range(8))), {}),
    ("data-header-names-a-missing-column", FIT,
     "the header names 4 columns (freq_mhz, t_k, sigma_k, weight) but the rows have 3",
     _data("# freq_mhz t_k sigma_k weight\n" + ROWS8.replace(",", " ")), {}),
    ("data-nan-temperature", FIT, "T = nan in an unflagged channel",
     _data("freq;T;weight\n" + "".join(f"{50 + i};{'nan' if i == 3 else 100 - i};1\n"
                                       for i in range(8))), {}),
    ("sky-map-astropy-warnings", ["simulate", "--set", "sky.map={tmp}/bad.fits", "--set",
                                  "beam.kind=gaussian", "--set", "sky.nside=8", "--set",
                                  "freqs.step_mhz=10.0", "--out", "{out}"],
     "no binary-table extension (HEALPix FITS maps store pixels in a BINTABLE); astropy: "
     "Error validating header", _bad_fits, {}),
]
