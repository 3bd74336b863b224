"""``eorinfer signal``: JSON contract, parameter setting, plots and clear errors."""

import json

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.cli.signal import parse_freqs
from eorinfer.errors import ConfigError
from eorinfer.signal import get_signal_model


def _json(capsys, argv):
    assert main(["signal", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_tanh_json_contract(capsys):
    out = _json(capsys, ["--set", "signal.model=tanh", "--freqs", "40:200:1"])
    freq = np.array(out["freq_mhz"])
    np.testing.assert_array_equal(freq, np.arange(40.0, 201.0))
    m = get_signal_model("tanh")
    np.testing.assert_allclose(out["dtb_mk"], m(freq, m.theta_from()), rtol=1e-12)
    tp = out["turning_points"]
    assert set(tp) == {"B", "C", "D"}
    assert 60 < tp["C"][0] < 75 and tp["D"][0] > 100
    assert out["tau_e"] == pytest.approx(m.tau_e(m.theta_from()))
    assert out["params"]["J0"] == 10.0 and out["units"]["T0"] == "K"


def test_set_changes_the_model_and_gaussian_trough_is_exact(capsys):
    out = _json(capsys, ["--set", "signal.model=gaussian", "--param", "A=-150", "--param",
                         "nu0=82.5", "--param", "b=10", "--freqs", "50:110:0.5"])
    assert out["turning_points"] == {"B": None, "C": [82.5, -140.0], "D": None}
    assert min(out["dtb_mk"]) == pytest.approx(-140.0)
    assert len(out["freq_mhz"]) == 121


def test_nuisance_is_implied_by_setting_one(capsys):
    base = _json(capsys, ["--set", "signal.model=tanh", "--freqs", "50:110:1"])
    shifted = _json(capsys, ["--set", "signal.model=tanh", "--param", "b_T=7.5",
                             "--freqs", "50:110:1"])
    np.testing.assert_allclose(np.array(shifted["dtb_mk"]) - base["dtb_mk"], 7.5, atol=1e-10)


def test_histories_in_json(capsys):
    out = _json(capsys, ["--set", "signal.model=tanh", "--histories", "--freqs", "50:110:10"])
    h = out["histories"]
    assert {"z", "J_alpha", "T_K", "T_S", "Q", "x_e"} <= set(h)
    assert len(h["z"]) == len(h["T_S"])


def test_text_output(capsys):
    assert main(["signal", "--set", "signal.model=gaussian"]) == 0
    text = capsys.readouterr().out
    assert "turning point C:   70.000 MHz   -100.000 mK" in text
    assert "turning point B: absent" in text


def test_plot_writes_an_image(tmp_path, capsys):
    path = tmp_path / "tanh" / "signal.png"
    assert main(["signal", "--set", "signal.model=tanh", "--out", str(path.parent)]) == 0
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert height > width  # spectrum plus three history panels stacked
    assert not list(path.parent.glob("*.tmp*"))


@pytest.mark.parametrize("argv, needle", [
    (["--set", "signal.model=ares"], "signal.model = 'ares'.*tanh, gaussian"),
    (["--set", "signal.model=tanh", "--set", "signal.convention=x"],
     "signal.convention.*ares, consistent"),
    (["--set", "signal.model=tanh", "--param", "J1=3"], "signal.params.J1.*J0, zJ, dzJ"),
    (["--set", "signal.model=tanh", "--param", "dzJ=0"], "signal.params.dzJ = 0.0"),
    (["--set", "signal.model=tanh", "--param", "J0"], "--param = 'J0'.*NAME=VALUE"),
    (["--set", "signal.model=tanh", "--param", "J0=abc"], "--param J0 = 'abc'.*a number"),
    (["--set", "signal.model=gaussian", "--freqs", "0:100:1"], "--freqs"),
    (["--set", "signal.model=gaussian", "--freqs", "100:50:1"], "--freqs"),
    (["--set", "signal.model=gaussian", "--set", "signal.nuisance=true"], "signal.nuisance"),
])
def test_bad_input_is_a_clear_error(capsys, argv, needle):
    assert main(["signal", *argv]) == 2
    import re

    assert re.search(needle, capsys.readouterr().err)


def test_parse_freqs_inclusive_and_two_part():
    np.testing.assert_allclose(parse_freqs("50:110:0.1")[[0, -1]], [50.0, 110.0])
    assert parse_freqs("50:110:0.1").size == 601
    np.testing.assert_array_equal(parse_freqs("50:52"), [50.0, 51.0, 52.0])
    with pytest.raises(ConfigError):
        parse_freqs("50:60:0")


def test_physical_json_is_fast(capsys):
    try:
        get_signal_model("physical")
    except ConfigError:
        pytest.skip("physical model not available in this tree")
    out = _json(capsys, ["--set", "signal.model=physical"])
    assert out["tau_e"] is not None and 0.03 < out["tau_e"] < 0.15
    nu_c, t_c = out["turning_points"]["C"]
    assert 55 < nu_c < 85 and t_c < -50
    assert min(out["dtb_mk"]) == pytest.approx(t_c, abs=1.0)
    # spectrum, turning points, tau_e and histories once the model is built (the one-off
    # build of its tables is reported separately as build_s)
    assert out["evaluate_s"] < 1.0


def test_describe_lists_parameters_and_domains(capsys):
    out = _json(capsys, ["--set", "signal.model=tanh", "--describe"])
    p = out["params"]
    assert list(p)[:3] == ["J0", "zJ", "dzJ"]
    assert p["dzJ"]["lower"] == 0.0 and p["dzJ"]["open_lower"] and p["dzJ"]["upper"] is None
    assert p["J0"]["unit"] == "J21" and p["J0"]["default"] == 10.0
    assert main(["signal", "--set", "signal.model=gaussian", "--describe"]) == 0
    text = capsys.readouterr().out
    assert "sigma  default 10" in text and "(0, inf]" in text


def test_physical_options_are_refused_for_other_models(capsys):
    assert main(["signal", "--set", "signal.model=tanh",
                 "--set", "signal.parameterisation=xi"]) == 2
    assert "signal.parameterisation = 'xi'" in capsys.readouterr().err


def test_physical_xi_parameterisation(capsys):
    try:
        get_signal_model("physical")
    except ConfigError:
        pytest.skip("physical model not available in this tree")
    direct = _json(capsys, ["--set", "signal.model=physical", "--freqs", "50:110:2"])
    xi = _json(capsys, ["--set", "signal.model=physical", "--set", "signal.parameterisation=xi",
                        "--freqs", "50:110:2"])
    assert list(xi["params"]) == ["T_min", "xi_LW", "xi_X", "xi_UV"]
    # the signal depends only on the xi combinations (Mirocha et al. 2015)
    np.testing.assert_allclose(xi["dtb_mk"], direct["dtb_mk"], atol=1e-6)


@pytest.mark.parametrize("argv", [["signal", "--set", "signal.model=gaussian", "--json"],
                                  ["signal", "--set", "signal.model=tanh", "--json"],
                                  ["--version"]])
def test_light_commands_import_no_heavy_module(argv):
    """`eorinfer signal` (tanh: turning points refined without scipy) and `--version` must not
    pay for scipy or the imports of the heavy commands."""
    import subprocess
    import sys

    code = ("import sys; from eorinfer.cli import main; "
            f"rc = main({argv!r}); "
            "heavy = [m for m in ('eorinfer.cli.design', 'eorinfer.cli.run', "
            "'eorinfer.cli.simulate', 'matplotlib', 'scipy') if m in sys.modules]; "
            "print('HEAVY', heavy, rc, file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert "HEAVY [] 0" in out.stderr, out.stderr


def test_physical_from_the_disk_cache_imports_no_scipy_and_gives_the_same_numbers(tmp_path):
    """`eorinfer signal --set signal.model=physical` on an empty user cache reads the tables
    shipped with the package: the same numbers as a run that builds them (EORINFER_NO_CACHE=1),
    to rtol 1e-12, and no scipy, matplotlib or xarray import.

    The shipped tables were built on another machine (another CAMB/scipy/libm build), so the
    two runs may differ by a unit or two in the last place: not bit for bit. A last-place change
    can flip one comparison of the turning points' golden-section search, so those are compared
    to the search's own tolerance (1e-6 relative)."""
    import json as _json_mod
    import os
    import subprocess
    import sys

    try:
        get_signal_model("physical")
    except ConfigError:
        pytest.skip("physical model not available in this tree")
    pytest.importorskip("camb")  # the uncached run builds the CAMB tables
    env = {**os.environ, "EORINFER_CACHE": str(tmp_path)}
    env.pop("EORINFER_NO_CACHE", None)
    code = ("import sys; from eorinfer.cli import main; "
            "rc = main(['signal', '--set', 'signal.model=physical', '--json']); "
            "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'matplotlib', "
            "'xarray', 'healpy', 'astropy', 'arviz', "
            "'camb'} | ({'eorinfer.config'} & set(sys.modules)));"
            " "
            "print('HEAVY', heavy, rc, file=sys.stderr)")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env=e) for e in ({**env, "EORINFER_NO_CACHE": "1"}, env)]
    cold, warm = (_json_mod.loads(r.stdout) for r in runs)
    assert not list(tmp_path.rglob("*.npz"))  # nothing built, so nothing stored
    assert "HEAVY [] 0" in runs[1].stderr, runs[1].stderr
    assert "scipy" in runs[0].stderr  # the uncached run built the tables (solve_ivp)
    scale = float(np.max(np.abs(cold["dtb_mk"])))
    np.testing.assert_allclose(warm["dtb_mk"], cold["dtb_mk"], rtol=1e-12, atol=1e-12 * scale)
    assert warm["tau_e"] == pytest.approx(cold["tau_e"], rel=1e-12, abs=0.0)
    assert warm["turning_points"].keys() == cold["turning_points"].keys()
    for name, point in cold["turning_points"].items():
        if point is None:  # a turning point outside the band
            assert warm["turning_points"][name] is None, name
            continue
        np.testing.assert_allclose(warm["turning_points"][name], point, rtol=1e-6, err_msg=name)
    assert -140.0 < warm["turning_points"]["C"][1] < -120.0  # the default ARES-like trough
