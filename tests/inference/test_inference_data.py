import numpy as np
import pytest
from scipy import stats

from eorinfer.config import load_config
from eorinfer.errors import ConfigError, InputError
from eorinfer.pipeline.observed_data import mock_data, read_spectrum_data, relative_noise
from eorinfer.products.design import DesignProduct, write_design

FREQ = np.arange(50.0, 111.0)


def test_radiometer_noise_is_the_papers_number():
    cfg = load_config(None, ['beam.kind="gaussian"', "noise.eta_max=2.5"])
    rel = relative_noise(cfg, FREQ)
    assert rel[0] == pytest.approx(2.5 / np.sqrt(1e6 * 10 * 86400))
    assert rel[0] == pytest.approx(2.7e-6, rel=0.01)  # Delta_rel of the paper
    single = load_config(None, ['beam.kind="gaussian"'])
    assert relative_noise(single, FREQ)[0] == pytest.approx(1 / np.sqrt(1e6 * 864000))


def _design(tmp_path, freqs):
    n = 4
    prod = DesignProduct(freq_mhz=freqs, weights=np.ones((freqs.size, n)), x_m=np.zeros(n),
                         y_m=np.zeros(n), kept=np.ones(n, bool),
                         eta_max=np.linspace(2.5, 1.5, freqs.size))
    return write_design(prod, tmp_path / "design.nc")


def test_eta_max_from_the_design_and_its_coverage(tmp_path):
    path = _design(tmp_path, np.arange(50.0, 111.0, 5.0))
    cfg = load_config(None, ['beam.kind="station"', f'design.file="{path}"',
                             'noise.radiometer="appendix"'])
    rel = relative_noise(cfg, FREQ)
    assert rel[0] * np.sqrt(864000e6) == pytest.approx(2.5)
    assert rel[-1] * np.sqrt(864000e6) == pytest.approx(1.5)
    assert rel[30] * np.sqrt(864000e6) == pytest.approx(2.0)  # 80 MHz, linear in between
    short = _design(tmp_path, np.arange(60.0, 101.0, 5.0))
    cfg = load_config(None, ['beam.kind="station"', f'design.file="{short}"',
                             'noise.radiometer="appendix"'])
    with pytest.raises(ConfigError, match="cover"):
        relative_noise(cfg, FREQ)
    with pytest.raises(ConfigError, match="noise.eta_max"):
        relative_noise(load_config(None, ['beam.kind="station"']), FREQ)


def test_mock_noise_is_seeded_and_radiometric():
    cfg = load_config(None, ['beam.kind="gaussian"', "noise.eta_max=2.5",
                             'signal.model="gaussian"'])
    sky = 3000.0 * (FREQ / 75.0) ** -2.6
    d1 = mock_data(cfg, sky_k=sky, freq_mhz=FREQ)
    d2 = mock_data(cfg, sky_k=sky, freq_mhz=FREQ)
    assert np.array_equal(d1.t_k, d2.t_k)
    truth = sky + 1e-3 * np.asarray(d1.meta["signal_mk"])
    assert np.allclose(d1.sigma_k, truth * 2.5 / np.sqrt(864000e6))
    z = []
    for seed in range(20):
        c = load_config(None, ['beam.kind="gaussian"', "noise.eta_max=2.5",
                               'signal.model="gaussian"', f"noise.seed={seed}"])
        d = mock_data(c, sky_k=sky, freq_mhz=FREQ)
        z.append((d.t_k - truth) / d.sigma_k)
    assert stats.kstest(np.concatenate(z), "norm").pvalue > 1e-3
    assert d1.truth["A"] == -100.0 and "a7" in d1.truth


def test_read_text_spectrum_and_bad_values(tmp_path):
    t = 3000.0 * (FREQ / 75.0) ** -2.6
    good = tmp_path / "s.txt"
    np.savetxt(good, np.column_stack([FREQ, t, 0.01 * np.ones_like(t)]))
    data = read_spectrum_data(good)
    assert np.allclose(data.t_k, t) and np.allclose(data.sigma_k, 0.01)
    two = tmp_path / "two.txt"
    np.savetxt(two, np.column_stack([FREQ, t]))
    with pytest.raises(InputError, match="sigma"):
        read_spectrum_data(two)
    cfg = load_config(None, ['beam.kind="gaussian"'])
    # exact radiometer (default): the receiver noise adds to the sky
    assert np.allclose(read_spectrum_data(two, cfg).sigma_k, (t + 250.0) / np.sqrt(864000e6))
    cfg = load_config(None, ['beam.kind="gaussian"', 'noise.radiometer="appendix"'])
    assert np.allclose(read_spectrum_data(two, cfg).sigma_k, t / np.sqrt(864000e6))
    for bad in (np.nan, -1.0):
        tb = t.copy()
        tb[3] = bad
        p = tmp_path / "bad.txt"
        np.savetxt(p, np.column_stack([FREQ, tb]))
        with pytest.raises(InputError, match="53"):
            read_spectrum_data(p, cfg)
