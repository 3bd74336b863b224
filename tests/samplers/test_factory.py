"""One sampler factory: configured values and study overrides reach the adapters, defaults
live in the configuration only, and the old study keys map onto the same run."""

import dataclasses
import inspect
import warnings

import pytest

from eorinfer.config import config_from_dict, load_config
from eorinfer.config.inference import DynestyConfig, EmceeConfig, RefereeConfig, SamplerConfig
from eorinfer.errors import ConfigError
from eorinfer.pipeline.sbc import sbc_sampler
from eorinfer.samplers import from_config
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.emcee import EmceeSampler
from eorinfer.samplers.referee import ImportanceReferee


def _new_cfg(*overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)  # the new spellings never warn
        return load_config(None, list(overrides))


def test_factory_builds_each_sampler_with_the_configured_values():
    cfg = _new_cfg("sampler.emcee.walkers=20", "sampler.emcee.moves=de",
                   "sampler.checkpoint_every_s=5.0", "sampler.dynesty.nlive=77",
                   "sampler.dynesty.maxcall=5000", "sampler.referee.advanced.df=5.0",
                   "sampler.referee.draws=1000", "sampler.referee.advanced.prior_share=0.4")
    emcee = from_config("emcee", cfg.sampler)
    assert isinstance(emcee, EmceeSampler)
    assert emcee.kwargs["walkers"] == 20 and emcee.kwargs["moves"] == "de"
    assert emcee.kwargs["checkpoint_every"] == 5.0 and emcee.kwargs["steps"] == 3000
    dyn = from_config("dynesty", cfg.sampler)
    assert isinstance(dyn, DynestySampler)
    assert dyn.kwargs["nlive"] == 77 and dyn.kwargs["maxcall"] == 5000
    assert dyn.kwargs["checkpoint_every"] == 5.0
    ref = from_config("referee", cfg.sampler)
    assert isinstance(ref, ImportanceReferee)
    assert (ref.df, ref.n_draws, ref.prior_share, ref.widen) == (5.0, 1000, 0.4, 2.0)


def test_overrides_change_only_their_keys():
    cfg = _new_cfg("sampler.dynesty.sample=rwalk", "sampler.dynesty.nlive=300")
    dyn = from_config("dynesty", cfg.sampler, {"dynesty": {"nlive": 50}, "checkpoint_every_s": 9.0})
    assert dyn.kwargs["nlive"] == 50 and dyn.kwargs["sample"] == "rwalk"
    assert dyn.kwargs["checkpoint_every"] == 9.0
    emcee = from_config("emcee", cfg.sampler, {"emcee": {"steps": 111}})
    assert emcee.kwargs["steps"] == 111 and emcee.kwargs["walkers"] == 32
    assert from_config("dynesty", cfg.sampler).kwargs["nlive"] == 300  # the config is untouched


def test_sbc_and_compare_take_their_overrides():
    cfg = _new_cfg("sampler.emcee.moves=de", "sbc.sampler.emcee.walkers=16",
                   "compare.sampler.dynesty.nlive=90", "sbc.n_post=50")
    emcee = sbc_sampler("emcee", cfg)
    # [sbc.sampler] merged onto its small defaults, and [sampler] beneath both
    assert emcee.kwargs["walkers"] == 16 and emcee.kwargs["steps"] == 6000
    assert emcee.kwargs["moves"] == "de" and emcee.kwargs["ess_min"] == 50.0
    dyn = sbc_sampler("dynesty", cfg)
    assert (dyn.kwargs["nlive"], dyn.kwargs["dlogz"], dyn.kwargs["sample"]) == (150, 0.5, "unif")
    assert dyn.kwargs["ess_min"] == 50.0
    cmp = from_config("dynesty", cfg.sampler, cfg.compare.sampler, section="compare.sampler")
    assert cmp.kwargs["nlive"] == 90 and cmp.kwargs["dlogz"] == 0.1
    # an explicit ess_min in [sbc.sampler] wins over n_post
    cfg = _new_cfg("sbc.sampler.dynesty.ess_min=20.0")
    assert sbc_sampler("dynesty", cfg).kwargs["ess_min"] == 20.0


@pytest.mark.parametrize("where, override, key", [
    ("factory", {"emcee": {"walkerz": 3}}, "sbc.sampler.emcee.walkerz"),
    ("factory", {"dynesty": {"nlive": "many"}}, "sbc.sampler.dynesty.nlive"),
    ("config", "sbc.sampler.emcee.walkerz=3", "sbc.sampler.emcee.walkerz"),
    ("config", "compare.sampler.dynesty.nlve=3", "compare.sampler.dynesty.nlve"),
    ("config", "sbc.sampler.name=emcee", "sbc.sampler.name"),
    ("config", "sampler.referee.advanced.prior_share=1.5", "sampler.referee.advanced.prior_share"),
    ("config", "sampler.referee.advanced.df=0", "sampler.referee.advanced.df"),
])
def test_a_bad_override_fails_in_one_line_naming_the_key(where, override, key):
    with pytest.raises(ConfigError) as err:
        if where == "factory":
            from_config("emcee", load_config(None).sampler, override, section="sbc.sampler")
        else:
            load_config(None, [override])
    assert err.value.field == key
    assert "\n" not in str(err.value) and str(err.value).startswith(key)


def test_unknown_sampler_name_fails():
    with pytest.raises(ConfigError, match="sampler.name"):
        from_config("both", load_config(None).sampler)


def test_the_removed_study_keys_are_refused_naming_their_replacement():
    # the 0.1 spellings (read with a warning then) are refused in 0.2.0, in a file and in --set;
    # every old key is covered in tests/unit/test_config_removed.py
    with pytest.raises(ConfigError, match="sbc.sampler.emcee.walkers instead") as err:
        load_config(None, ["sbc.walkers=8"])
    assert err.value.field == "sbc.walkers"
    with pytest.raises(ConfigError, match="compare.sampler.dynesty.nlive instead"):
        config_from_dict({"compare": {"nlive": 40}})


def test_a_file_with_sbc_sampler_keeps_the_other_small_defaults():
    cfg = config_from_dict({"sbc": {"sampler": {"emcee": {"walkers": 20}}}})
    assert cfg.sbc.sampler["emcee"] == {"walkers": 20, "ensembles": 4, "steps": 6000,
                                        "check_every": 300}
    assert cfg.sbc.sampler["dynesty"]["nlive"] == 150
    # the resolved table round-trips through config_complete.toml's dictionary
    from eorinfer.config import config_to_dict

    assert config_from_dict(config_to_dict(cfg)) == cfg


def _defaults(cls):
    """A section's defaults by key, its ``advanced`` sub-table's keys flattened into them."""
    out = {f.name: (f.default if f.default is not dataclasses.MISSING else f.default_factory())
           for f in dataclasses.fields(cls)}
    adv = out.pop("advanced", None)
    return {**out, **(_defaults(type(adv)) if adv is not None else {})}


def test_adapter_defaults_cannot_disagree_with_the_configuration():
    sc = SamplerConfig()
    for cls, section in ((EmceeSampler, EmceeConfig), (DynestySampler, DynestyConfig)):
        want = sc.kwargs_for(cls.name)
        assert {k: cls.default_kwargs[k] for k in want} == want
        # every configuration key reaches the adapter, the checkpoint interval included
        assert set(_defaults(section)) | {"checkpoint_every"} == set(want)
        assert cls.default_kwargs["checkpoint_every"] == _defaults(SamplerConfig)[
            "checkpoint_every_s"] == 60.0
        # an adapter built without arguments is the configured default one
        assert cls().kwargs == from_config(cls.name, load_config(None).sampler).kwargs
    sig = inspect.signature(ImportanceReferee.__init__).parameters
    want = sc.kwargs_for("referee")
    assert {k: sig[k].default for k in want} == want
    assert set(want) == (set(_defaults(RefereeConfig)) - {"run", "draws"}) | {"n_draws"}
    assert vars(ImportanceReferee()) == vars(from_config("referee", load_config(None).sampler))
