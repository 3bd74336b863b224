"""The model registry and the one interface every model shares."""

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.config.models import SignalConfig
from eorinfer.errors import ConfigError
from eorinfer.signal import SIGNAL_MODELS, SignalModel, get_signal_model, signal_from_config

PHENOMENOLOGICAL = ("tanh", "gaussian", "flattened_gaussian", "none")
NU = np.arange(40.0, 201.0, 1.0)


@pytest.mark.parametrize("name", PHENOMENOLOGICAL)
def test_every_model_shares_the_interface(name):
    m = get_signal_model(name)
    assert isinstance(m, SignalModel)
    names = m.param_names
    assert tuple(m.defaults) == names == tuple(m.units) == tuple(m.bounds)
    for lo, hi in m.bounds.values():
        assert lo <= hi
    theta = m.theta_from()
    one = m(NU, theta)
    assert one.shape == (NU.size,) and np.all(np.isfinite(one))
    batch = m(NU, np.vstack([theta, theta]))
    assert batch.shape == (2, NU.size)
    np.testing.assert_allclose(batch[1], one, rtol=1e-14, atol=1e-14)
    out = m.evaluate(NU)
    np.testing.assert_array_equal(out.dtb_mk, one)
    assert set(out.turning_points) == {"B", "C", "D"}
    assert set(m.describe()) == set(names)


def test_none_model_is_zero_with_no_parameters():
    m = get_signal_model("none")
    assert m.param_names == ()
    np.testing.assert_array_equal(m(NU, np.zeros(0)), 0.0)
    assert m.evaluate(NU).turning_points == {"B": None, "C": None, "D": None}


def test_unknown_names_list_the_known_ones():
    with pytest.raises(ConfigError, match="signal.model.*tanh, gaussian"):
        get_signal_model("ares")
    with pytest.raises(ConfigError, match="signal.convention.*ares, consistent"):
        get_signal_model("tanh", convention="mirocha")
    with pytest.raises(ConfigError, match="signal.gaussian"):
        get_signal_model("gaussian", nuisance=True)


def test_physical_is_registered_lazily():
    assert "physical" in SIGNAL_MODELS
    try:
        m = get_signal_model("physical")
    except ConfigError as exc:  # the physical model has not landed in this tree
        assert "not available" in str(exc)
    else:
        assert isinstance(m, SignalModel)


def test_signal_from_config_and_from_toml_overrides():
    model, theta = signal_from_config(SignalConfig(model="gaussian", params={"A": -200.0}))
    np.testing.assert_array_equal(theta, [-200.0, 70.0, 10.0, 0.0])
    cfg = load_config(None, ["signal.model='tanh'", "signal.nuisance=true",
                             "signal.params.b_T=5.0"])
    model, theta = signal_from_config(cfg.signal)
    assert model.param_names[-4:] == ("s_T", "b_T", "s_nu", "b_nu")
    assert theta[model.param_names.index("b_T")] == 5.0


def test_signal_from_config_rejects_bad_params():
    with pytest.raises(ConfigError, match="signal.params.dzJ"):
        signal_from_config(SignalConfig(model="tanh", params={"dzJ": 0.0}))
    with pytest.raises(ConfigError, match="signal.params.J1.*J0, zJ"):
        signal_from_config(SignalConfig(model="tanh", params={"J1": 1.0}))
    with pytest.raises(ConfigError, match="signal.nuisance"):
        signal_from_config(SignalConfig(model="gaussian", nuisance=True))


def test_physical_only_options_are_refused_elsewhere():
    with pytest.raises(ConfigError, match="signal.parameterisation"):
        signal_from_config(SignalConfig(model="tanh", parameterisation="xi"))
    with pytest.raises(ConfigError, match="signal.hmf_model"):
        signal_from_config(SignalConfig(model="gaussian", hmf_model="PS"))


def test_frequency_checks_are_not_fooled_by_the_grid_cache():
    m = get_signal_model("gaussian")
    theta = m.theta_from()
    m(NU, theta)
    with pytest.raises(Exception, match="1-D"):
        m(NU.reshape(1, -1), theta)
    bad = NU.copy()
    bad[3] = -1.0
    with pytest.raises(ConfigError, match="freq_mhz = -1.0"):
        m(bad, theta)
    with pytest.raises(ConfigError, match="freq_mhz"):
        m(np.array([50.0, np.nan]), theta)
