"""Text spectra as people write them: separators, decimal commas, free text in comments.

Every layout of the same table must give the arrays of the plain whitespace file bit for bit;
a table that cannot be read names the separator and decimal mark it was read with.
"""

from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from eorinfer.errors import InputError
from eorinfer.inference.textspec import (
    TableFormat,
    detect_format,
    read_text_spectrum,
    strip_free_text,
)

_RNG = np.random.default_rng(21)
_FREQ = 50.0 + 0.390625 * np.arange(40) + _RNG.uniform(0, 0.01, 40)
_T = 3000.0 * (_FREQ / 75.0) ** -2.5 + _RNG.normal(0, 0.05, 40)
_SIGMA = _RNG.uniform(0.01, 0.03, 40)
# shortest round-trip text of each value, so the file holds exactly these floats
ROWS = [(repr(float(f)), repr(float(t)), repr(float(s))) for f, t, s in zip(_FREQ, _T, _SIGMA)]


def _shift(text, exponent):
    """The number ``text`` with its decimal point moved (exact, as a unit conversion)."""
    return str(Decimal(text).scaleb(exponent))


def _table(sep, decimal_comma=False):
    def cell(x):
        return x.replace(".", ",") if decimal_comma else x
    return "".join(sep.join(cell(x) for x in row) + "\n" for row in ROWS)


PLAIN = "freq_mhz t_k sigma_k\n" + _table(" ")

LAYOUTS = {
    "csv": "freq_mhz,t_k,sigma_k\n" + _table(","),
    "csv_spaces": "freq_mhz, t_k, sigma_k\n" + _table(", "),
    "semicolon": "freq_mhz;t_k;sigma_k\n" + _table(";"),
    "semicolon_decimal_comma": "freq_mhz;t_k;sigma_k\n" + _table(";", True),
    "tab": "freq_mhz\tt_k\tsigma_k\n" + _table("\t"),
    "tab_decimal_comma": "freq_mhz\tt_k\tsigma_k\n" + _table("\t", True),
    "blanks_decimal_comma": "# freq_mhz t_k sigma_k\n" + _table("   ", True),
    "comment_free_text_parens": "# nu_mhz t_k sigma_k  (mock: 13x13, 10 days)\n" + _table(" "),
    "comment_trailing_words": "# nu_mhz t_k sigma_k   mock run of 10 days\n" + _table(" "),
    "csv_comment_free_text": "# freq_mhz,t_k,sigma_k (mock: 13x13, 10 days)\n" + _table(","),
    "header_free_text_parens": "freq [MHz] T (K) sigma (1 sd, K)\n" + _table(" "),
    "free_comments_above": "# EDGES-like mock, written 2026-12-25\n# freq_mhz t_k sigma_k\n"
                           "# (values in K)\n\n" + _table(" "),
    "free_text_only": "# observed at the site in 2016, 10 days\n" + _table(" "),
    "crlf_semicolon_decimal_comma": ("freq_mhz;t_k;sigma_k\n" + _table(";", True)).replace(
        "\n", "\r\n"),
    "suffix_units_ghz_mk": "nu_ghz;t_mk;sigma_mk\n" + "".join(
        ";".join(_shift(x, e) for x, e in zip(row, (-3, 3, 3))).replace(".", ",") + "\n"
        for row in ROWS),
}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / f"{name}.txt"
    p.write_bytes(text.encode())
    return p


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_every_format_reads_the_plain_arrays_to_the_last_bit(tmp_path, name):
    ref = read_text_spectrum(_write(tmp_path, "plain", PLAIN))
    got = read_text_spectrum(_write(tmp_path, name, LAYOUTS[name]))
    assert ref.freq_mhz.tobytes() == _FREQ.tobytes()  # the plain file holds these floats
    assert ref.t_k.tobytes() == _T.tobytes()
    for a, b in ((got.freq_mhz, ref.freq_mhz), (got.t_k, ref.t_k), (got.sigma_k, ref.sigma_k)):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    assert got.lines.size == len(ROWS)


def test_free_text_comment_is_not_a_header(tmp_path):
    got = read_text_spectrum(_write(tmp_path, "f", LAYOUTS["free_text_only"]))
    assert got.columns == {"freq": "column 0", "t": "column 1", "sigma": "column 2"}
    mock = read_text_spectrum(_write(tmp_path, "m", LAYOUTS["comment_free_text_parens"]))
    assert mock.columns == {"freq": "nu_mhz", "t": "t_k", "sigma": "sigma_k"}
    assert mock.units == {"freq": "MHz", "t": "K", "sigma": "K"}


def test_unit_in_parentheses_is_still_a_unit(tmp_path):
    p = _write(tmp_path, "u", "f (GHz); T (mK)\n0,0752;1234,5\n0,0756;1200,25\n")
    ts = read_text_spectrum(p)
    assert ts.freq_mhz.tolist() == [75.2, 75.6] and ts.t_k.tolist() == [1.2345, 1.20025]
    assert ts.units == {"freq": "GHz", "t": "mK"}
    assert strip_free_text("sigma_k (mock: 13x13, 10 days)").strip() == "sigma_k"
    assert strip_free_text("freq (GHz)") == "freq (GHz)"


@pytest.mark.parametrize("rows, fmt", [
    (["50.5;1234.5;0.02"], TableFormat(";")),
    (["50,5;1234,5;0,02"], TableFormat(";", True)),
    (["50;1234;1", "51;1200,5;1"], TableFormat(";", True)),  # the mark of a later row counts
    (["50\t1234.5"], TableFormat("\t")),
    (["50,5\t1234,5"], TableFormat("\t", True)),
    (["50,1234.5,0.02"], TableFormat(",")),
    (["50.5, 1234.5"], TableFormat(",")),
    (["50 1234.5 0.02"], TableFormat(None)),
    (["50,5  1234,5  0,02"], TableFormat(None, True)),
])
def test_detect_format(rows, fmt):
    assert detect_format(rows) == fmt


@pytest.mark.parametrize("text, fragment", [
    # decimal commas in a comma-separated table: 6 cells, not 3; the message says how to fix
    ("freq_mhz,t_k,sigma_k\n50,5,1234,5,0,02\n51,5,1200,25,0,02\n",
     "line 2: 6 columns, expected 3 (freq_mhz, t_k, sigma_k; columns separated by ','); if "
     "the numbers use decimal commas, separate the columns with ';' or tabs"),
    ("freq_mhz;t_k;sigma_k\n50,5;1234.5;0,02\n51,5;1200,25;0,02\n",
     "line 2, column 'freq_mhz': '50,5' is not a number (columns separated by ';'; a decimal "
     "comma is read only when every number of the table uses one"),
    ("freq_mhz;t_k;sigma_k\n50,5;1234,5;0,02\n51,5;1200.25;0,02\n",
     "line 3, column 't_k': '1200.25' is not a number (columns separated by ';', decimal "
     "commas; the table mixes decimal points and decimal commas)"),
    ("freq;brightness\n50;1\n51;2\n",
     "line 1: no t column among freq, brightness (columns separated by ';')"),
    ("# freq_mhz t_k sigma_k weight\n50 1000 0.1\n51 990 0.1\n",
     "line 1: the header names 4 columns (freq_mhz, t_k, sigma_k, weight) but the rows have 3 "
     "(columns separated by blanks)"),
    ("freq,T\n50,1000\n51,\n52,990\n",
     "line 3, column 'T': '' is not a number (columns separated by ',')"),
    ("freq,T,weight\n50,1000,1\n51,nan,1\n",
     "line 3, column 'T': T = nan in an unflagged channel"),
    ("freq,T,sigma\n50,1000,0.1\n51,1000,-0.5\n",
     "line 3, column 'sigma': sigma = -0.5 in an unflagged channel"),
])
def test_unreadable_tables_name_the_format_and_plain_numbers(tmp_path, text, fragment):
    p = _write(tmp_path, "bad", text)
    with pytest.raises(InputError) as err:
        read_text_spectrum(p)
    msg = str(err.value)
    assert fragment in msg and str(p) in msg
    assert "np." not in msg and "\n" not in msg


def test_bad_fits_map_folds_astropy_warnings_into_one_line(tmp_path, capfd):
    import healpy as hp

    from eorinfer.sky.io import read_healpix_map

    good = tmp_path / "good.fits"
    hp.write_map(str(good), np.arange(192, dtype=float), overwrite=True, dtype=np.float64)
    raw = bytearray(good.read_bytes())
    i = raw.find(b"NAXIS2  =")
    raw[i:i + 80] = b"NAXIS2  =              garbage / rows".ljust(80)
    bad = tmp_path / "bad.fits"
    bad.write_bytes(bytes(raw))
    capfd.readouterr()
    with pytest.raises(InputError) as err:
        read_healpix_map(bad)
    msg = str(err.value)
    assert "no binary-table extension" in msg and "astropy: " in msg and "NAXIS2" in msg
    assert "\n" not in msg
    out = capfd.readouterr()
    assert "VerifyWarning" not in out.err + out.out


def test_the_bundled_release_layout_reads_the_same_in_every_separator(tmp_path):
    """The EDGES-like file through load_measured, re-written with ';' and decimal commas."""
    from eorinfer.config import load_config
    from eorinfer.inference.synthetic import bundled_path
    from eorinfer.pipeline.measured_data import load_measured

    text = Path(bundled_path()).read_text()
    head, body = text.split("\n", 2)[:2], text.split("\n", 2)[2]
    semi = "\n".join([head[0] + " (mock: EDGES-like, 2018 layout)", head[1].replace(",", ";"),
                      body.replace(",", ";").replace(".", ",")])
    cfg = load_config(None, ['noise.model="fit"', 'signal.model="none"'])
    ref = load_measured(cfg, bundled_path())
    got = load_measured(cfg, _write(tmp_path, "semi", semi))
    assert ref.freq_mhz.size == 112
    for a, b in ((got.freq_mhz, ref.freq_mhz), (got.t_k, ref.t_k), (got.sigma_k, ref.sigma_k),
                 (got.weights, ref.weights)):
        assert a.tobytes() == b.tobytes()
    assert got.meta["flagged_mhz"] == ref.meta["flagged_mhz"]
