import pytest

from eorinfer.config import (
    check_same_config,
    config_from_dict,
    load_config,
    read_config_complete,
    write_config_complete,
)
from eorinfer.errors import ConfigError, InputError


def test_defaults_and_overrides():
    cfg = load_config(None, ["sky.spectral_index=-2.6", "site.latitude_deg=30",
                             "sky.map=../shared/data/haslam408_nside64.fits",
                             "observation.lst_bins=24"])
    assert cfg.sky.spectral_index == -2.6
    assert cfg.site.latitude_deg == 30.0
    assert cfg.sky.map.endswith("haslam408_nside64.fits")
    assert cfg.observation.lst_bins == 24
    assert cfg.freqs.grid().size == 61


@pytest.mark.parametrize("override, field", [
    ("sky.spectral_idx=-2.6", "sky.spectral_idx"),
    ("freqs.stop_mhz=10", "freqs.stop_mhz"),
    ("freqs.start_mhz=-1", "freqs.start_mhz"),
    ("site.latitude_deg=91", "site.latitude_deg"),
    ("beam.kind=banana", "beam.kind"),
    ("observation.lst_bins=1.5", "observation.lst_bins"),
    ("nosuchsection.x=1", "nosuchsection"),
])
def test_bad_values_name_the_field(override, field):
    with pytest.raises(ConfigError) as info:
        load_config(None, [override])
    assert info.value.field == field
    assert field in str(info.value)


def test_typo_in_file_is_an_error(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text("[sky]\nspectral_indx = -2.5\n")
    with pytest.raises(ConfigError, match="did you mean 'spectral_index'"):
        load_config(p)


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sky\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_config(bad)


def test_relative_paths_resolve_against_the_file(tmp_path):
    (tmp_path / "sub").mkdir()
    p = tmp_path / "sub" / "a.toml"
    p.write_text('[sky]\nmap = "../m.fits"\n')
    cfg = load_config(p)
    assert cfg.sky.map == str((tmp_path / "m.fits").resolve())


def test_priors_validated():
    with pytest.raises(ConfigError, match="priors.a.min"):
        config_from_dict({"priors": {"a": {"dist": "uniform", "min": 2.0, "max": 1.0}}})
    cfg = config_from_dict({"priors": {"a": {"dist": "normal", "mean": 0, "sd": 1}}})
    assert cfg.priors["a"].sd == 1.0


def test_config_complete_roundtrip(tmp_path):
    cfg = load_config(None, ["noise.seed=5", "signal.params={J0=3.0}"])
    path = write_config_complete(cfg, tmp_path)
    back, meta = read_config_complete(path)
    assert back == cfg
    assert back.noise.seed == 5 and meta["eorinfer_version"]
    check_same_config(cfg, tmp_path)
    with pytest.raises(ConfigError, match="same configuration"):
        check_same_config(load_config(None, ["noise.seed=6"]), tmp_path)


def test_top_level_seed_is_refused():
    """The old master seed seeded nothing: removed in 0.2.0, the error names the real seeds."""
    with pytest.raises(ConfigError, match="noise.seed, sampler.seed") as err:
        load_config(None, ["seed=5"])
    assert err.value.field == "seed"
    assert not hasattr(load_config(None), "seed")
