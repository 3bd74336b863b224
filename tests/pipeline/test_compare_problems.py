"""``compare_problems``: Bayes factors between Python-built problems, against quadrature."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eorinfer.errors import ConfigError


@pytest.fixture(scope="module")
def problems():
    """A power-law sky with a 150 mK Gaussian trough; the trough model (one free amplitude)
    against no signal, both with a marginalised linlog foreground."""
    import eorinfer
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.inference.priors import Fixed, Uniform
    from eorinfer.products.observed import ObservedSpectrum
    from eorinfer.signal.gaussian import GaussianModel

    freq = np.arange(55.0, 101.0, 1.0)
    sigma = np.full(freq.size, 0.03)  # K
    trough = -0.10 * np.exp(-0.5 * ((freq - 75.0) / 8.0) ** 2)
    t_k = 1500.0 * (freq / 75.0) ** -2.5 + trough
    t_k = t_k + np.random.default_rng(4).standard_normal(freq.size) * sigma
    data = ObservedSpectrum(freq_mhz=freq, t_k=t_k, sigma_k=sigma)
    fg = ForegroundBasis(freq, "linlog", 3, 75.0, -2.5)
    with_dip = eorinfer.Problem.from_objects(
        data, fg, GaussianModel(), priors={"A": Uniform(-300.0, 0.0), "nu0": Fixed(75.0),
                                           "sigma": Fixed(8.0), "b": Fixed(0.0)})
    none = eorinfer.Problem.from_objects(data, fg, None, priors={})
    return {"gaussian": with_dip, "none": none}


def _quadrature_logz(problem) -> float:
    """ln Z of the one-parameter problem by brute force: ln L on a fine grid of A."""
    from scipy.special import logsumexp

    a = np.linspace(-300.0, 0.0, 6001)
    assert tuple(problem.likelihood.param_names) == ("A", "nu0", "sigma", "b")
    theta = np.column_stack([a, np.full(a.size, 75.0), np.full(a.size, 8.0), np.zeros(a.size)])
    logl = np.asarray(problem.likelihood.log_likelihood(theta), float)
    return float(logsumexp(logl) + np.log(a[1] - a[0]) - np.log(300.0))


@pytest.mark.parametrize(("seeds", "nlive"), [
    ((1,), 60), pytest.param((1, 2, 3), 200, marks=pytest.mark.slow)])
def test_ln_b_matches_quadrature_within_its_error(problems, tmp_path, seeds, nlive):
    from eorinfer.pipeline.compare_problems import FILE, compare_problems

    out = compare_problems(problems, reference="none", seeds=seeds,
                           settings={"nlive": nlive, "dlogz": 0.1}, outdir=tmp_path)
    rows = {r["model"]: r for r in out["rows"]}
    assert [r["model"] for r in out["rows"]] == ["gaussian", "none"]
    exact_none = float(problems["none"].likelihood.log_likelihood(
        problems["none"].priors.full(np.zeros(0))))
    assert rows["none"]["logz_mean"] == pytest.approx(exact_none, abs=1e-12)  # no sampling
    exact_b = _quadrature_logz(problems["gaussian"]) - exact_none
    got, err = rows["gaussian"]["ln_bayes_vs_reference"], rows["gaussian"]["ln_bayes_err"]
    assert 0.0 < err < 0.6
    assert rows["gaussian"]["few_seeds"] is (len(seeds) < 3)  # fewer than 3 seeds: flagged
    assert rows["gaussian"]["n_seeds"] == len(seeds)
    assert abs(got - exact_b) < 3.0 * err, (got, exact_b, err)
    # the power of the check: ln B is far from 0 in its own error (moderate evidence: the
    # linlog foreground absorbs part of the 100 mK trough at 30 mK noise)
    assert exact_b > 10.0 * err and rows["gaussian"]["verdict"] == "moderate (for)"
    # the full likelihood's maximum: the trough model fits to the noise, no-signal does not
    assert 0.7 * 30.0 < rows["gaussian"]["residual_rms_mk"] < rows["none"]["residual_rms_mk"]
    assert rows["gaussian"]["residual_rms_mk"] < 1.3 * 30.0  # fits to the 30 mK noise
    assert rows["gaussian"]["k"] == 1 + 4 and rows["none"]["k"] == 4
    written = json.loads((tmp_path / FILE).read_text())
    assert written["rows"][0]["model"] == "gaussian" and written["provenance"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [FILE]


def test_bad_inputs_are_one_line_errors(problems):
    import dataclasses

    import eorinfer
    from eorinfer.pipeline.compare_problems import compare_problems

    with pytest.raises(ConfigError, match="at least two"):
        compare_problems({"none": problems["none"]})
    with pytest.raises(ConfigError, match="reference"):
        compare_problems(problems, reference="tanh")
    p = problems["none"]
    shifted = dataclasses.replace(p.data, t_k=p.data.t_k + 1e-3)
    other = eorinfer.Problem.from_objects(shifted, p.sky_model.foreground, None, priors={})
    with pytest.raises(ConfigError, match="same spectrum"):
        compare_problems({"a": p, "b": other})
    with pytest.raises(ConfigError, match="an eorinfer.Problem"):
        compare_problems({"a": p, "b": "tanh"})
