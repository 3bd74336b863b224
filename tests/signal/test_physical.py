"""Physical (ARES-like) model: limits, ARES's published brackets, spec reference numbers,
degeneracy, convergence and the fast integrator against solve_ivp."""

import dataclasses

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal.base import z_to_freq
from eorinfer.signal.cosmology import J21_PHOTON, MPC_CM, MSUN_G, YEAR_S
from eorinfer.signal.physical import ARES, PhysicalModel
from eorinfer.signal.recombination import dark_ages_history
from eorinfer.signal.spin import delta_tb, saturated_amplitude

NU = np.arange(30.0, 200.0, 1.0)


@pytest.fixture(scope="module")
def ares():
    return PhysicalModel()


@pytest.fixture(scope="module")
def default_eval(ares):
    return ares.evaluate(np.arange(50.0, 111.0))


def test_constructible_with_no_arguments_and_parameters():
    m = PhysicalModel()
    assert m.param_names == ("T_min", "f_star", "N_lw", "f_X", "N_ion", "f_esc")
    assert PhysicalModel(parameterisation="xi").param_names == ("T_min", "xi_LW", "xi_X",
                                                                "xi_UV")
    np.testing.assert_allclose(m.xi(m.theta_from())[0], [1e4, 969.0, 0.1, 40.0])
    for bad in ({"f_star": 0.0}, {"f_esc": 1.5}, {"T_min": 0.0}, {"N_lw": -1.0}):
        with pytest.raises(ConfigError, match=f"signal.params.{next(iter(bad))}"):
            m.theta_from(bad)
    with pytest.raises(ConfigError, match="signal.convention"):
        PhysicalModel(convention="bogus")
    with pytest.raises(ConfigError, match="signal.parameterisation"):
        PhysicalModel(parameterisation="tanh")
    with pytest.raises(ConfigError, match="freq_mhz"):
        m(np.array([100.0, 300.0]), m.theta_from())


def test_no_sources_follows_dark_ages():
    m = PhysicalModel(parameterisation="xi")
    h = m.solve({"xi_LW": 0.0, "xi_X": 0.0, "xi_UV": 0.0})
    da = dark_ages_history(m.cosmo)
    assert np.all(h.J_alpha == 0) and np.all(h.Q < 1e-7)
    # adiabatic + Compton cooling: T_K within 0.5 % of the recombination-era T_gas
    np.testing.assert_allclose(h.T_K, da.T_gas(h.z), rtol=5e-3)
    # collisional coupling only: delta T_b equals the dark-ages curve within 0.1 mK
    _, dtb_da = delta_tb(h.z, da.T_gas(h.z), 0.0, x_HII=da.x_e(h.z), x_e=da.x_e(h.z),
                         cosmo=m.cosmo)
    assert np.max(np.abs(h.dtb - dtb_da)) < 0.1
    assert h.dtb[0] < -30 and abs(h.dtb[-1]) < 0.01  # coupling dies away with density


def test_saturated_coupling_hot_gas_limit():
    m = PhysicalModel(convention="consistent", parameterisation="xi")
    h = m.solve({"xi_LW": 1e6, "xi_X": 10.0, "xi_UV": 0.0})
    ok = (h.T_K > 100 * h.T_gamma) & (h.x_bar < 0.9)
    assert ok.sum() > 20
    t0 = saturated_amplitude(h.z[ok], m.cosmo) * (1 - h.x_bar[ok])
    np.testing.assert_allclose(h.T_S[ok] / h.T_K[ok], 1.0, atol=0.01)
    np.testing.assert_allclose(h.dtb[ok], t0, rtol=0.015)


def test_default_model_inside_ares_test_brackets(ares, default_eval):
    tp = default_eval.turning_points
    z = {k: 1420.405751768 / tp[k][0] - 1 for k in "BCD"}
    assert 25 < z["B"] < 35
    assert 10 < z["C"] < 25 and -250 < tp["C"][1] < 0
    assert 6 < z["D"] < 15 and 0 < tp["D"][1] < 30
    assert 0.04 < default_eval.tau_e < 0.15


@pytest.mark.parametrize("tables", ["camb", pytest.param("builtin",
                                                         marks=pytest.mark.camb_fallback)])
def test_spec_reference_numbers(tables):
    """Differences from the spec's ARES numbers follow the f_coll offset against ARES's table:
    J_alpha and the SFRD are in the ratio f_coll(ours) / f_coll(ARES) to within 2 % (CAMB with
    ARES's table recipe, the ``ares`` convention's: 1 to 0.2 %; Eisenstein-Hu fallback:
    1.10 at z = 30 ... 1.02 at z = 10)."""
    model = PhysicalModel(tables=tables)
    assert model.table_sources == {"dark_ages": tables, "transfer": tables}
    z = np.array([30.0, 25, 20, 15, 10])
    xi = model.xi(model.theta_from())
    obs = model._observables(z, xi, model.solve_state(xi))
    ratio_f = (model.sources.tables.fcoll(z, 1e4)
               / np.array([9.97e-8, 4.59e-6, 1.267e-4, 2.104e-3, 2.112e-2]))
    j = obs["J_alpha"][:, 0] / J21_PHOTON
    ratio_j = j / np.array([0.020, 0.475, 5.91, 36.1, 94.2])
    np.testing.assert_allclose(ratio_j, ratio_f, rtol=0.02)
    sfrd = 0.1 * model.cosmo.rho_b0 * obs["dfcoll_dt"][:, 0] * YEAR_S * MPC_CM**3 / MSUN_G
    ratio_s = sfrd / np.array([9.15e-6, 2.37e-4, 3.28e-3, 2.29e-2, 7.23e-2])
    np.testing.assert_allclose(ratio_s, ratio_f, rtol=0.02)
    if tables == "camb":
        np.testing.assert_allclose(ratio_f, 1.0, atol=2e-3)  # ARES's own table recipe
    else:
        assert abs(ratio_f[0] - 1.0) > 0.08 and abs(ratio_f[-1] - 1.0) < 0.025  # max at z=30
    # the reionisation figures hold within their stated precision with either table
    out = model.evaluate(np.arange(50.0, 111.0))
    h = out.histories
    z_half = np.interp(0.5, h["Q"], h["z"])
    assert z_half == pytest.approx(8.65, abs=0.15)
    assert np.interp(6.0, h["z"][::-1], h["Q"][::-1]) == pytest.approx(0.787, abs=0.01)
    assert out.tau_e == pytest.approx(0.070, abs=0.004)
    assert 0.05 < np.interp(6.0, h["z"][::-1], h["x_e"][::-1]) < 0.1  # bulk x_e ~ 7 % at z=6


def test_four_parameter_degeneracy(ares):
    th = ares.theta_from()
    other = ares.theta_from({"f_star": 0.2, "N_lw": 4845.0, "f_X": 0.5, "N_ion": 2000.0})
    np.testing.assert_allclose(ares(NU, other), ares(NU, th), rtol=0, atol=1e-10)
    mxi = PhysicalModel(parameterisation="xi")
    np.testing.assert_allclose(mxi(NU, mxi.theta_from()), ares(NU, th), atol=1e-10)


def test_batch_equals_single(ares):
    th = ares.theta_from()
    batch = np.array([th, th * [3, 1, 1, 1, 1, 1], th * [1, 0.5, 1, 10, 1, 1]])
    out = ares(NU, batch)
    assert out.shape == (3, NU.size)
    for row, th_i in zip(out, batch):
        np.testing.assert_allclose(row, ares(NU, th_i), atol=1e-4)  # mK


@pytest.mark.parametrize("convention", ["ares", "consistent"])
def test_halving_the_step_changes_less_than_0p1_mk(convention):
    a = PhysicalModel(convention=convention)
    b = PhysicalModel(convention=convention, n_steps=2 * a.n_steps)
    for th in (a.theta_from(), a.theta_from({"T_min": 3e3, "f_X": 10.0}),
               a.theta_from({"T_min": 1e5, "f_X": 0.1, "f_esc": 0.5})):
        assert np.max(np.abs(a(NU, th) - b(NU, th))) < 0.1


@pytest.mark.parametrize("convention", ["ares", "consistent"])
def test_fast_matches_reference_solve_ivp(convention):
    fast = PhysicalModel(convention=convention)
    ref = PhysicalModel(convention=convention, method="reference")
    diff = np.max(np.abs(fast(NU, fast.theta_from()) - ref(NU, ref.theta_from())))
    print(f"{convention}: max |fast - reference| = {diff:.4f} mK")
    assert diff < 0.1


def test_ares_dfdz_pitfall_shifts_turning_points():
    """SIGNAL_MODEL §13.5: the total derivative moves C by ~0.75 MHz and D by ~3 MHz."""
    a = PhysicalModel()
    t = PhysicalModel(convention=dataclasses.replace(ARES, dfdz="total"))
    tpa, tpt = a.turning_points(a.theta_from()), t.turning_points(t.theta_from())
    assert -1.2 < tpt["C"][0] - tpa["C"][0] < -0.3
    assert -4.5 < tpt["D"][0] - tpa["D"][0] < -1.5


def test_consistent_convention_differs_in_the_documented_direction(default_eval):
    c = PhysicalModel(convention="consistent")
    ev = c.evaluate(np.arange(50.0, 111.0))
    hc, ha = ev.histories, default_eval.histories
    # no (1 - Q) factor: bubbles fill completely; ARES's stay below 0.999
    assert hc["Q"][-1] == 1.0 and ha["Q"][-1] < 0.999 + 1e-12
    # far fewer X-ray ionisations per photon (15 vs 49.7): a less ionised bulk IGM
    assert hc["x_e"][-1] < 0.6 * ha["x_e"][-1]
    assert ev.tau_e > default_eval.tau_e


def test_evaluate_outputs_are_consistent(ares, default_eval):
    h = default_eval.histories
    for key in ("z", "J_alpha", "T_K", "T_S", "Q", "x_e", "x_HII", "dtb", "sfrd"):
        assert h[key].shape == h["z"].shape
    # the spectrum is the history read at z(nu)
    nu_h = z_to_freq(h["z"])
    np.testing.assert_allclose(np.interp(default_eval.freq_mhz, nu_h, h["dtb"]),
                               default_eval.dtb_mk, atol=0.05)
    tp = default_eval.turning_points["C"]
    assert tp[1] <= default_eval.dtb_mk.min() + 1e-9
    # below nu(z_i) the dark-ages history is used, without sources
    low = ares(np.array([15.0, 20.0]), ares.theta_from())
    assert np.all(low < -20)


# strong X-ray heating with few ionising photons: the bulk IGM passes 1e4 K, where
# collisional ionisation and Ly-alpha cooling couple x and T_K stiffly (the integrator
# sub-steps there); found by a prior scan, where it once gave 2 mK on halving the step
HOT = [np.array([5.834e3, 1.601e4, 9.485, 2.134]), np.array([1.573e3, 2.003e4, 4.399, 1.072])]


@pytest.mark.parametrize("convention", ["ares", "consistent"])
def test_hot_igm_corner_converges(convention):
    a = PhysicalModel(convention=convention, parameterisation="xi")
    b = PhysicalModel(convention=convention, parameterisation="xi", n_steps=2 * a.n_steps)
    for th in HOT:
        assert np.max(np.abs(a(NU, th) - b(NU, th))) < 0.1
        assert a.solve(th).T_K.max() > 5e3


@pytest.mark.slow
@pytest.mark.parametrize("convention", ["ares", "consistent"])
def test_fast_matches_reference_in_extreme_corners(convention):
    fast = PhysicalModel(convention=convention, parameterisation="xi")
    ref = PhysicalModel(convention=convention, parameterisation="xi", method="reference")
    extremes = HOT + [np.array([300.0, 1e5, 100.0, 1e3]), np.array([1e6, 10.0, 1e-4, 1.0]),
                      np.array([1e4, 10.0, 100.0, 1.0]), np.array([500.0, 1e4, 10.0, 100.0])]
    for th in extremes:
        diff = np.max(np.abs(fast(NU, th) - ref(NU, th)))
        print(f"{convention} {th}: max |fast - reference| = {diff:.3f} mK")
        assert diff < 0.5


def test_source_scalings():
    m = PhysicalModel(parameterisation="xi")
    h1 = m.solve({"xi_LW": 969.0})
    h2 = m.solve({"xi_LW": 2 * 969.0})
    np.testing.assert_allclose(h2.J_alpha, 2 * h1.J_alpha, rtol=1e-12)  # local J ~ emissivity
    # ionising photons only grow bubbles: at z > 20, where Q < 1e-2, N_ion barely matters
    hi = NU < z_to_freq(20.0)
    d1 = m(NU[hi], m.theta_from({"xi_UV": 40.0}))
    d2 = m(NU[hi], m.theta_from({"xi_UV": 80.0}))
    assert np.max(np.abs(d1 - d2)) < 0.5
    # Press-Schechter has fewer rare haloes at high z than Sheth-Tormen: a later trough
    ps = PhysicalModel(hmf_model="PS")
    assert ps.turning_points(ps.theta_from())["C"][0] > m.turning_points(m.theta_from())["C"][0]


def test_lower_z_final_extends_the_band():
    m = PhysicalModel(z_final=3.0)
    assert m.nu_max_mhz == pytest.approx(1420.405751768 / 4)
    out = m(np.array([110.0, 300.0]), m.theta_from())
    ref = PhysicalModel()(np.array([110.0]), m.theta_from())
    assert out[0] == pytest.approx(ref[0], abs=0.05)  # the grid differs, the physics not
    assert 0 <= out[1] < 5  # mostly ionised by z = 3.7


def test_missing_turning_points_are_none():
    m = PhysicalModel(parameterisation="xi")
    no_heating = m.turning_points(np.array([1e4, 969.0, 1e-4, 40.0]))
    assert no_heating["D"] is None and no_heating["C"][1] < -140  # colder gas, deeper trough
    assert no_heating["B"] is not None
    # coupling already strong at z_i = 60: the dTb rise from the dark ages (B) is gone
    early = m.turning_points(np.array([30.0, 1e7, 0.1, 40.0]))
    assert early["B"] is None and early["C"] is not None and early["D"] is not None
