"""One sampler factory: configured values and study overrides reach the adapters, defaults
live in the configuration only, and the old study keys map onto the same run."""

import dataclasses
import inspect
import warnings

import numpy as np
import pytest

from eorinfer.config import config_from_dict, load_config
from eorinfer.config.inference import DynestyConfig, EmceeConfig, RefereeConfig, SamplerConfig
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import LinearGaussianLikelihood
from eorinfer.inference.priors import Normal, PriorSet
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
                   "sampler.dynesty.maxcall=5000", "sampler.referee.df=5.0",
                   "sampler.referee.draws=1000", "sampler.referee.prior_share=0.4")
    emcee = from_config("emcee", cfg)
    assert isinstance(emcee, EmceeSampler)
    assert emcee.kwargs["walkers"] == 20 and emcee.kwargs["moves"] == "de"
    assert emcee.kwargs["checkpoint_every"] == 5.0 and emcee.kwargs["steps"] == 3000
    dyn = from_config("dynesty", cfg)
    assert isinstance(dyn, DynestySampler)
    assert dyn.kwargs["nlive"] == 77 and dyn.kwargs["maxcall"] == 5000
    assert dyn.kwargs["checkpoint_every"] == 5.0
    ref = from_config("referee", cfg)
    assert isinstance(ref, ImportanceReferee)
    assert (ref.df, ref.n_draws, ref.prior_share, ref.widen) == (5.0, 1000, 0.4, 2.0)


def test_overrides_change_only_their_keys():
    cfg = _new_cfg("sampler.dynesty.sample=rwalk", "sampler.dynesty.nlive=300")
    dyn = from_config("dynesty", cfg, {"dynesty": {"nlive": 50}, "checkpoint_every_s": 9.0})
    assert dyn.kwargs["nlive"] == 50 and dyn.kwargs["sample"] == "rwalk"
    assert dyn.kwargs["checkpoint_every"] == 9.0
    emcee = from_config("emcee", cfg, {"emcee": {"steps": 111}})
    assert emcee.kwargs["steps"] == 111 and emcee.kwargs["walkers"] == 32
    assert from_config("dynesty", cfg).kwargs["nlive"] == 300  # the config is untouched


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
    cmp = from_config("dynesty", cfg, cfg.compare.sampler, section="compare.sampler")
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
    ("config", "sampler.referee.prior_share=1.5", "sampler.referee.prior_share"),
    ("config", "sampler.referee.df=0", "sampler.referee.df"),
])
def test_a_bad_override_fails_in_one_line_naming_the_key(where, override, key):
    with pytest.raises(ConfigError) as err:
        if where == "factory":
            from_config("emcee", load_config(None), override, section="sbc.sampler")
        else:
            load_config(None, [override])
    assert err.value.field == key
    assert "\n" not in str(err.value) and str(err.value).startswith(key)


def test_unknown_sampler_name_fails():
    with pytest.raises(ConfigError, match="sampler.name"):
        from_config("both", load_config(None))


OLD_NEW = [
    (["sbc.walkers=8", "sbc.steps=3000", "sbc.ensembles=3", "sbc.check_every=200",
      "sbc.burn=100", "sbc.nlive=60", "sbc.dlogz=1.0", "sbc.dynesty_sample=rwalk"],
     ["sbc.sampler.emcee.walkers=8", "sbc.sampler.emcee.steps=3000",
      "sbc.sampler.emcee.ensembles=3", "sbc.sampler.emcee.check_every=200",
      "sbc.sampler.emcee.burn=100", "sbc.sampler.dynesty.nlive=60",
      "sbc.sampler.dynesty.dlogz=1.0", "sbc.sampler.dynesty.sample=rwalk"]),
    (["compare.nlive=40", "compare.dlogz=0.5"],
     ["compare.sampler.dynesty.nlive=40", "compare.sampler.dynesty.dlogz=0.5"]),
    (["sampler.referee=true", "sampler.referee_draws=2000"],
     ["sampler.referee.run=true", "sampler.referee.draws=2000"]),
]


@pytest.mark.parametrize("old, new", OLD_NEW)
def test_deprecated_keys_give_the_same_configuration_and_warn(old, new):
    with pytest.warns(FutureWarning, match="deprecated configuration keys") as rec:
        from_set = load_config(None, old)
    assert len(rec) == 1 and all(o.split("=")[0] in str(rec[0].message) for o in old)
    # the same keys in a file (TOML tables) as in --set
    raw: dict = {}
    for text in old:
        key, value = text.split("=")
        *path, last = key.split(".")
        node = raw
        for p in path:
            node = node.setdefault(p, {})
        node[last] = {"true": True}.get(value, value)
        if isinstance(node[last], str) and node[last][0].isdigit():
            node[last] = float(value) if "." in value else int(value)
    with pytest.warns(FutureWarning):
        from_file = config_from_dict(raw)
    assert from_set == from_file == _new_cfg(*new)


def test_deprecated_keys_map_to_the_same_run():
    # a real (small) fit with the sampler built from each spelling: identical draws
    rng = np.random.default_rng(3)
    x = np.linspace(-0.5, 0.5, 20)
    design = np.vander(x, 2, increasing=True)
    like = LinearGaussianLikelihood(design, design @ np.array([0.5, 1.0])
                                    + 0.1 * rng.standard_normal(20), np.full(20, 0.1))
    priors = PriorSet(like.param_names, {n: Normal(0.0, 3.0) for n in like.param_names})
    with pytest.warns(FutureWarning):
        old = load_config(None, ["compare.nlive=30", "compare.dlogz=1.0"])
    new = _new_cfg("compare.sampler.dynesty.nlive=30", "compare.sampler.dynesty.dlogz=1.0")
    runs = [from_config("dynesty", c, c.compare.sampler, section="compare.sampler").run(
        like, priors, seed=5) for c in (old, new)]
    assert runs[0].samples.shape[0] > 30
    np.testing.assert_array_equal(runs[0].samples, runs[1].samples)
    assert runs[0].logz == runs[1].logz


def test_both_spellings_at_once_is_an_error():
    with pytest.raises(ConfigError, match="only one of sbc.walkers"):
        config_from_dict({"sbc": {"walkers": 8, "sampler": {"emcee": {"walkers": 9}}}})


def test_a_file_with_sbc_sampler_keeps_the_other_small_defaults():
    cfg = config_from_dict({"sbc": {"sampler": {"emcee": {"walkers": 20}}}})
    assert cfg.sbc.sampler["emcee"] == {"walkers": 20, "ensembles": 4, "steps": 6000,
                                        "check_every": 300}
    assert cfg.sbc.sampler["dynesty"]["nlive"] == 150
    # the resolved table round-trips through config_complete.toml's dictionary
    from eorinfer.config import config_to_dict

    assert config_from_dict(config_to_dict(cfg)) == cfg


def _defaults(cls):
    return {f.name: (f.default if f.default is not dataclasses.MISSING else f.default_factory())
            for f in dataclasses.fields(cls)}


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
        assert cls().kwargs == from_config(cls.name, load_config(None)).kwargs
    sig = inspect.signature(ImportanceReferee.__init__).parameters
    want = sc.kwargs_for("referee")
    assert {k: sig[k].default for k in want} == want
    assert set(want) == (set(_defaults(RefereeConfig)) - {"run", "draws"}) | {"n_draws"}
    assert vars(ImportanceReferee()) == vars(from_config("referee", load_config(None)))
