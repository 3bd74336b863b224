"""``fit`` takes a Python-built :class:`eorinfer.Problem`; it never runs a design."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.errors import ConfigError

# the quick start on a Gaussian beam (no design), a short dynesty run: a few seconds
SMALL = ["beam.kind=gaussian", "sky.nside=16", "freqs.step_mhz=2", "sampler.name=dynesty",
         "sampler.dynesty.nlive=60", "sampler.dynesty.dlogz=2.0", "sampler.progress=false"]


@pytest.fixture(scope="module")
def quick():
    """The configuration, its mock data, and the same problem built from objects."""
    import eorinfer
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.inference.priors import Fixed, LogUniform, Uniform
    from eorinfer.pipeline.defaults import default_config
    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.signal.tanh import TanhModel

    cfg = default_config(SMALL)
    data = mock_data(cfg)
    fg = ForegroundBasis(data.freq_mhz, "logpoly", 7, cfg.foreground.ref_freq_mhz,
                         cfg.foreground.beta)
    priors = {"J0": Uniform(1.0, 50.0), "zJ": Uniform(14.0, 26.0), "dzJ": Fixed(3.0),
              "T0": LogUniform(100.0, 10000.0), "zT": Uniform(4.0, 14.0), "dzT": Fixed(4.0),
              "x0": Fixed(1.0), "zx": Fixed(10.0), "dzx": Fixed(2.0)}
    # sigma from the data's own temperature, what [noise] temperature = "data" means
    by_hand = eorinfer.Problem.from_objects(data, fg, TanhModel(), priors=priors,
                                            sigma_k=data.t_k * data.rel_noise)
    return cfg, data, by_hand


def test_fit_of_a_python_built_problem_equals_fit_of_the_configuration_bitwise(quick, tmp_path):
    from eorinfer.pipeline.fit import fit
    from eorinfer.products.result_io import read_result

    cfg, data, by_hand = quick
    from_cfg = fit(cfg, "dynesty", tmp_path / "cfg", data=data, plots=False)["dynesty"]
    from_obj = fit(cfg, "dynesty", tmp_path / "obj", problem=by_hand, plots=False)["dynesty"]
    assert from_obj.param_names == from_cfg.param_names == ("J0", "zJ", "T0", "zT")
    np.testing.assert_array_equal(from_obj.samples, from_cfg.samples)
    np.testing.assert_array_equal(from_obj.weights, from_cfg.weights)
    assert from_obj.logz == from_cfg.logz and from_obj.logzerr == from_cfg.logzerr
    # what was written is what was returned, and the folder records the problem
    np.testing.assert_array_equal(read_result(tmp_path / "obj" / "dynesty.nc").samples,
                                  from_obj.samples)
    text = (tmp_path / "obj" / "config_complete.toml").read_text()
    assert "[meta.problem]" in text and 'source = "Problem"' in text
    assert (tmp_path / "obj" / "verdicts.json").is_file()


def test_a_folder_holds_the_runs_of_one_problem(quick, tmp_path):
    import dataclasses

    import eorinfer
    from eorinfer.pipeline.fit import fit

    cfg, data, by_hand = quick
    fit(cfg, "dynesty", tmp_path / "obj", problem=by_hand, plots=False)
    other_data = dataclasses.replace(data, t_k=data.t_k * (1.0 + 1e-6))
    other = eorinfer.Problem.from_objects(other_data, by_hand.sky_model.foreground,
                                          by_hand.sky_model.signal,
                                          priors={n: by_hand.priors.priors[n]
                                                  for n in by_hand.sky_model.signal_names},
                                          sigma_k=data.t_k * data.rel_noise)
    assert other.fingerprint()["data_digest"] != by_hand.fingerprint()["data_digest"]
    with pytest.raises(ConfigError, match="fingerprint"):
        fit(cfg, "dynesty", tmp_path / "obj", problem=other, resume=True, plots=False)
    with pytest.raises(ConfigError, match="made for a Python-built problem"):
        fit(cfg, "dynesty", tmp_path / "obj", data=data, resume=True, plots=False)
    # the same problem resumes (its finished run is read back, not rerun)
    again = fit(cfg, "dynesty", tmp_path / "obj", problem=by_hand, resume=True, plots=False)
    assert again["dynesty"].logz == fit(cfg, "dynesty", tmp_path / "obj", problem=by_hand,
                                        resume=True, plots=False)["dynesty"].logz


def test_a_problem_comes_alone(quick, tmp_path):
    from eorinfer.pipeline.fit import fit

    cfg, data, by_hand = quick
    with pytest.raises(ConfigError, match="problem"):
        fit(cfg, "dynesty", tmp_path, problem=by_hand, data=data)


def test_fit_without_a_configuration_is_the_quick_start(monkeypatch, tmp_path):
    """``fit()`` alone resolves the quick start: a station beam, whose design it refuses to run."""
    from eorinfer.pipeline.fit import fit

    with pytest.raises(ConfigError, match="design.file.*fit never runs the design"):
        fit(outdir=tmp_path / "fit")
    assert not (tmp_path / "fit" / "design").exists()
