"""The configuration keys removed in 0.2.0 are refused, naming the key that replaced each."""

from __future__ import annotations

import tomllib

import pytest

from eorinfer.config import load_config
from eorinfer.config.removed import REFEREE_BOOL, REMOVED, RENAMED
from eorinfer.errors import ConfigError

OLD_NEW = [(".".join(old), ".".join(new)) for old, new in RENAMED.items()]
VALUE = {"beam.design": "'d.nc'", "sbc.dynesty_sample": "'rwalk'", "sbc.dlogz": "0.5",
         "sbc.check_every": "200", "sampler.referee_draws": "2000",
         "compare.dlogz": "0.5", "sampler.emcee.log_space": "false",
         **{f"{t}.{n}.{k}": "0.4" for t in ("sampler", "sbc.sampler", "compare.sampler")
            for n, k in (("emcee", "independence_prior_share"), ("referee", "prior_share"),
                         ("referee", "widen"), ("referee", "widen_fit"), ("referee", "df"),
                         ("referee", "anneal_ess"))},
         "sbc.sampler.emcee.log_space": "false", "compare.sampler.emcee.log_space": "false",
         **{f"{t}.emcee.independence_pilot": "100"
            for t in ("sampler", "sbc.sampler", "compare.sampler")}}


@pytest.mark.parametrize(("old", "new"), OLD_NEW)
def test_a_renamed_key_is_refused_in_set_and_in_a_file(old, new, tmp_path):
    value = VALUE.get(old, "8")
    with pytest.raises(ConfigError) as err:
        load_config(None, [f"{old}={value}"])
    assert err.value.field == old and f"expected {new} instead" in str(err.value)
    section, key = old.rsplit(".", 1)  # [sampler.emcee] log_space = ... for a nested key
    path = tmp_path / "old.toml"
    path.write_text(f"[{section}]\n{key} = {value.replace(chr(39), chr(34))}\n")
    tomllib.loads(path.read_text())  # the file itself is valid TOML
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.field == old and f"expected {new} instead" in str(err.value)
    # and the new spelling of the same value is read
    load_config(None, [f"{new}={value}"])


def test_the_old_referee_bool_is_refused_but_its_table_reads():
    old, new = (".".join(p) for p in REFEREE_BOOL)
    with pytest.raises(ConfigError, match=f"expected {new} instead"):
        load_config(None, [f"{old}=true"])
    assert load_config(None, [f"{new}=true"]).sampler.referee.run is True


def test_the_removed_top_level_seed_is_refused_in_a_file(tmp_path):
    assert list(REMOVED) == ["seed"]
    path = tmp_path / "seed.toml"
    path.write_text("seed = 3\n[array]\nsize = 5\n")
    with pytest.raises(ConfigError, match="never seeded anything") as err:
        load_config(path)
    assert err.value.field == "seed" and "\n" not in str(err.value)
