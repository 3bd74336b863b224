"""Maximally smooth foregrounds (#25 item 4): the constrained fit, the diagnostic, a fit.

The spectrum: a smooth sky 3000 K (nu/75 MHz)^-2.5 exp(0.2 ln(nu/75 MHz)) on 101 channels
from 50 to 100 MHz, 10 mK noise, optionally a Gaussian 21 cm trough of -150 mK at 78 MHz,
width 8 MHz.
"""

from __future__ import annotations

import numpy as np
import pytest

import eorinfer
from eorinfer.foreground.factory import foreground_family
from eorinfer.foreground.maxsmooth import (
    MaxSmoothForeground,
    MaxSmoothProfileLikelihood,
    MsfSolver,
    smoothness_test,
)
from eorinfer.inference.build import Problem
from eorinfer.inference.model import ForegroundBasis
from eorinfer.inference.priors import Fixed, Uniform
from eorinfer.products.observed import ObservedSpectrum
from eorinfer.signal.gaussian import GaussianModel
from eorinfer.utils.registry import foregrounds

FREQ = np.linspace(50.0, 100.0, 101)
SIGMA = np.full(FREQ.size, 0.01)
TRUTH = {"A": -150.0, "nu0": 78.0, "sigma": 8.0}


def smooth_sky() -> np.ndarray:
    """K; p(x) = 3000 exp(0.2 x): every derivative of the polynomial part is positive."""
    return 3000.0 * (FREQ / 75.0) ** -2.5 * np.exp(0.2 * np.log(FREQ / 75.0))


def trough_k() -> np.ndarray:
    """The Gaussian 21 cm absorption in K."""
    return 1e-3 * TRUTH["A"] * np.exp(-0.5 * ((FREQ - TRUTH["nu0"]) / TRUTH["sigma"]) ** 2)


def noise(seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, SIGMA)


def test_registered_lazily_as_a_built_in_name() -> None:
    fam = foreground_family("maxsmooth", 4, 75.0, -2.5)
    assert isinstance(fam, MaxSmoothForeground) and fam.is_linear and fam.n_coef == 5
    foregrounds.validate("maxsmooth", "foreground.model")  # no error, nothing imported
    assert foregrounds.is_builtin("maxsmooth") and "maxsmooth" in foregrounds.builtin_names()
    assert "maxsmooth" not in foregrounds.plugins()
    assert foregrounds.load("maxsmooth") is MaxSmoothForeground


def test_inactive_constraints_give_the_unconstrained_polynomial() -> None:
    fam = MaxSmoothForeground(4, 75.0)
    solver = MsfSolver(fam, FREQ, SIGMA)
    t = smooth_sky()
    free, chi2_free = solver.unconstrained(t)
    qp, chi2_qp = solver.fit(t, (1, 1, 1), shortcut=False)  # the QP solved, not skipped
    assert np.max(np.abs(qp - free)) <= 1e-8 * np.max(np.abs(free))
    assert abs(chi2_qp - chi2_free) <= 1e-8 * max(chi2_free, 1.0)
    signs, best, _ = solver.best(t)
    assert signs == (1, 1, 1)
    np.testing.assert_allclose(best, free, rtol=0, atol=1e-8 * np.max(np.abs(free)))


def test_active_constraints_hold_and_cost_chi2() -> None:
    fam = MaxSmoothForeground(4, 75.0)
    solver = MsfSolver(fam, FREQ, SIGMA)
    t = smooth_sky() + trough_k() + noise()
    signs, coeffs, chi2 = solver.best(t)
    _, chi2_free = solver.unconstrained(t)
    assert chi2 > chi2_free
    for m, s in zip(range(2, 5), signs, strict=True):  # each derivative keeps its sign
        d = s * (fam.derivative_basis(FREQ, m) @ coeffs)
        assert d.min() >= -1e-9 * np.abs(d).max()
    # no other pattern does better (best() searched them all)
    assert all(solver.fit(t, p)[1] >= chi2 - 1e-9 for p in solver.patterns)


def test_diagnostic_passes_on_the_smooth_sky_and_fails_with_the_trough() -> None:
    fam = MaxSmoothForeground(5, 75.0)
    smooth = smoothness_test(FREQ, smooth_sky() + noise(), SIGMA, fam)
    assert smooth["passes"] and smooth["ratio"] - 1.0 <= smooth["threshold"]
    assert smooth["threshold"] == pytest.approx(3.0 * np.sqrt(2.0 / (FREQ.size - 6)))
    # the sky's second and third derivatives are positive; the highest orders follow noise
    assert smooth["signs"][:2] == "++" and "is maximally smooth" in smooth["line"]
    bumpy = smoothness_test(FREQ, smooth_sky() + trough_k() + noise(), SIGMA, fam)
    assert not bumpy["passes"] and bumpy["ratio"] - 1.0 > bumpy["threshold"]
    assert "NOT maximally smooth" in bumpy["line"]


def _problem(t_k: np.ndarray) -> Problem:
    data = ObservedSpectrum(freq_mhz=FREQ, t_k=t_k, sigma_k=SIGMA)
    priors = {"A": Uniform(-400.0, 0.0), "nu0": Uniform(65.0, 90.0),
              "sigma": Uniform(3.0, 15.0), "b": Fixed(0.0)}
    return Problem.from_objects(data, ForegroundBasis(FREQ, "maxsmooth", 4), GaussianModel(),
                                priors=priors)


def test_profile_likelihood_peaks_at_the_truth() -> None:
    prob = _problem(smooth_sky() + trough_k() + noise())
    like = prob.likelihood
    assert isinstance(like, MaxSmoothProfileLikelihood)
    assert prob.param_names == ("A", "nu0", "sigma")
    assert like.param_names == ("A", "nu0", "sigma", "b")  # b held at 0 by its prior
    truth = np.array([TRUTH["A"], TRUTH["nu0"], TRUTH["sigma"], 0.0])
    at_truth = like.log_likelihood(truth)
    for wrong in ([-75.0, 78.0, 8.0, 0.0], [-150.0, 70.0, 8.0, 0.0], [-150.0, 78.0, 4.0, 0.0]):
        assert like.log_likelihood(np.array(wrong)) < at_truth - 10.0
    batch = like.log_likelihood(np.vstack([truth, truth]))
    np.testing.assert_allclose(batch, at_truth)
    coeffs, cov = like.conditional_foreground(truth)
    assert coeffs.shape == (5,) and cov.shape == (5, 5)


def test_dynesty_recovers_the_absorption_within_3_sd() -> None:
    prob = _problem(smooth_sky() + trough_k() + noise())
    res = eorinfer.sample(prob, "dynesty", seed=2, nlive=60)
    mean, sd = res.mean(), res.std()
    for i, name in enumerate(res.param_names):
        assert abs(mean[i] - TRUTH[name]) < 3.0 * sd[i], (name, mean[i], sd[i])
    assert sd[0] < 50.0  # the amplitude is measured, not the prior's width (115 mK)


def test_no_worse_than_the_maxsmooth_package(tmp_path) -> None:
    """maxsmooth's 'log_polynomial' on p = T / (nu/nu_0)^beta, all signs tried ('qp').

    Its basis is log10(nu/nu_0)^k (the same functions, a_k rescaled by ln(10)^k), its
    derivatives are in log10(nu/nu_0) (the same signs; maxsmooth reports them negated), its
    objective the unweighted sum of squares (ours with sigma proportional to (nu/nu_0)^beta).
    Its cvxopt fits are maximally smooth but not always the optimum (measured with maxsmooth
    1.2.4: chi^2 107.86 vs 99.08 here for the smooth sky, 478.15 vs 478.05 with the trough).
    """
    dcf = pytest.importorskip("maxsmooth.DCF")
    pl = (FREQ / 75.0) ** -2.5
    fam = MaxSmoothForeground(4, 75.0)
    solver = MsfSolver(fam, FREQ, 0.01 * pl)
    pivot = int(np.argmin(np.abs(FREQ - 75.0)))
    for t in (smooth_sky() + noise(), smooth_sky() + trough_k() + noise()):
        _, coeffs, chi2 = solver.best(t)
        theirs = dcf.smooth(FREQ, t / pl, fam.n_coef, model_type="log_polynomial",
                            fit_type="qp", pivot_point=pivot, print_output=0,
                            base_dir=f"{tmp_path}/")
        their_chi2 = float(theirs.optimum_chi) / 0.01**2
        a = np.ravel(theirs.optimum_params) / np.log(10.0) ** np.arange(fam.n_coef)
        np.testing.assert_allclose(solver.basis @ a / pl, np.ravel(theirs.y_fit), rtol=1e-12)
        for m, s in zip(range(2, 5), -np.ravel(theirs.optimum_signs), strict=True):
            d = s * (fam.derivative_basis(FREQ, m) @ a)  # theirs is maximally smooth
            assert d.min() >= -1e-6 * np.abs(d).max()
        assert chi2 <= their_chi2 * (1 + 1e-9)  # ours the exact optimum, theirs no better
        assert their_chi2 == pytest.approx(chi2, rel=0.1)


@pytest.mark.slow
def test_eorinfer_fit_reports_the_smoothness_verdict(tmp_path, capsys) -> None:
    """`eorinfer fit` with foreground.model = "maxsmooth": the line and verdicts.json (~7 s)."""
    import json
    from pathlib import Path

    from eorinfer.cli import main

    toml = Path(__file__).resolve().parents[2] / "examples" / "foreground_fit.toml"
    out = tmp_path / "fit"
    code = main(["fit", str(toml), "--set", "foreground.model=maxsmooth", "--set",
                 "foreground.degree=4", "--set", "sampler.dynesty.nlive=60", "--set",
                 "sampler.progress=false", "--out", str(out), "--no-plots"])
    assert code == 0
    body = json.loads((out / "verdicts.json").read_text())
    diag = body["maxsmooth"]["dynesty"]
    assert diag["dof"] == 31 - 5 and len(diag["signs"]) == 3
    assert diag["passes"] == (diag["ratio"] - 1.0 <= diag["threshold"])
    assert diag["passes"]  # the simulated sky minus the fitted trough is smooth
    assert set(diag["median"]) == {"A", "nu0", "sigma", "b"} and diag["median"]["b"] == 0.0
    assert any(line.startswith("dynesty: maxsmooth: data - median signal is")
               for line in body["lines"])
    assert "maxsmooth: data - median signal is maximally smooth" in capsys.readouterr().err


def test_branch_and_bound_equals_every_pattern_solved_in_full() -> None:
    """best(): pruned, cutting-plane search = min over all 2^(N-1) full least-distance QPs."""
    from eorinfer.foreground.maxsmooth import _least_distance

    fam = MaxSmoothForeground(6, 75.0)
    solver = MsfSolver(fam, FREQ, SIGMA)
    rng = np.random.default_rng(5)
    for i in range(6):
        t = smooth_sky() + noise(10 + i) + rng.uniform(-3.0, 3.0) * trough_k()
        _, _, chi2 = solver.best(t)
        b = t * solver.w
        c0 = solver.q.T @ b
        full = []
        for signs in solver.patterns:
            e = solver._e_unit * np.repeat(np.asarray(signs, float), FREQ.size)[:, None]
            z = _least_distance(e, -(e @ c0))
            r = b - solver._aw @ ((solver.r_inv @ (z + c0)) / solver.scale)
            full.append(float(r @ r))
        assert chi2 == pytest.approx(min(full), rel=1e-9, abs=1e-9)
