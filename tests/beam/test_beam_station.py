"""Station beam P = |g|^2 |G_a|^2: brute-force sums, analytic interferometer, design.nc input."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam import StationBeam
from eorinfer.beam.analytic import GaussianBeam, IsotropicBeam
from eorinfer.config import load_config
from eorinfer.errors import InputError
from eorinfer.geometry import C_LIGHT_M_S, hemisphere
from eorinfer.pipeline.assemble_design import make_beam
from eorinfer.products.design import DesignProduct, write_design

FREQ = np.array([50.0, 80.0, 110.0])


def _grid(s=5, d=1.5):
    p, q = np.meshgrid(np.arange(s) - s // 2, np.arange(s) - s // 2)
    return d * p.ravel().astype(float), d * q.ravel().astype(float), p.ravel(), q.ravel()


def _brute(x, y, w, freq, n):
    out = np.zeros((freq.size, n.shape[0]), complex)
    for f, nu in enumerate(freq):
        k = 2 * np.pi * nu * 1e6 / C_LIGHT_M_S
        for i in range(x.size):
            out[f] += w[f, i] * np.exp(1j * k * (x[i] * n[:, 0] + y[i] * n[:, 1]))
    return out


@pytest.mark.parametrize("lattice", [True, False])
@pytest.mark.parametrize("complex_weights", [True, False])
def test_array_factor_equals_the_brute_force_sum(lattice, complex_weights, rng):
    x, y, _, _ = _grid()
    n = hemisphere(8).n
    w = rng.normal(size=(3, x.size)) + 1j * rng.normal(size=(3, x.size)) * complex_weights
    beam = StationBeam(IsotropicBeam(), x, y, w, FREQ, use_lattice=lattice)
    np.testing.assert_allclose(beam.array_factor(FREQ, n), _brute(x, y, w, FREQ, n),
                               rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("freq", [np.arange(50.0, 110.5, 1.0), np.array([50.0, 61.0, 110.0])],
                         ids=["uniform-channels", "irregular-channels"])
def test_scattered_layout_uses_the_general_path(rng, freq):
    x, y = rng.uniform(-10, 10, 17), rng.uniform(-10, 10, 17)
    w = rng.normal(size=(freq.size, 17))
    beam = StationBeam(IsotropicBeam(), x, y, w, freq)
    assert beam._lattice is None
    n = hemisphere(8).n
    np.testing.assert_allclose(beam.array_factor(freq, n), _brute(x, y, w, freq, n),
                               rtol=1e-10, atol=1e-10)


def test_two_element_interferometer_and_single_antenna():
    n = hemisphere(8).n
    x = np.array([0.0, 3.0])
    beam = StationBeam(IsotropicBeam(), x, np.zeros(2), np.ones((3, 2)), FREQ)
    k = 2 * np.pi * FREQ[:, None] * 1e6 / C_LIGHT_M_S
    np.testing.assert_allclose(beam.power(FREQ, n), 2 + 2 * np.cos(k * 3.0 * n[None, :, 0]),
                               rtol=1e-12, atol=1e-12)
    g = GaussianBeam(20.0, 75.0, 1.0)
    one = StationBeam(g, [0.0], [0.0], np.full((3, 1), 2.0), FREQ)
    np.testing.assert_allclose(one.power(FREQ, n), 4.0 * g.power(FREQ, n), rtol=1e-12)


def test_symmetric_real_weights_give_a_real_array_factor(rng):
    """Paper: w(p,q) = w(-p,q) = w(p,-q) makes G_a the cosine sum (real)."""
    x, y, p, q = _grid(7)
    base = rng.normal(size=(3, 4, 4))
    w = base[:, np.abs(q), np.abs(p)]
    beam = StationBeam(IsotropicBeam(), x, y, w, FREQ)
    af = beam.array_factor(FREQ, hemisphere(8).n)
    assert np.max(np.abs(af.imag)) < 1e-10 * np.max(np.abs(af.real))
    zen = beam.power(FREQ, np.array([[0.0, 0.0, 1.0]]))[:, 0]
    np.testing.assert_allclose(zen, w.sum(axis=1) ** 2, rtol=1e-12)


def test_channels_must_match_the_design():
    x, y, _, _ = _grid(3)
    beam = StationBeam(IsotropicBeam(), x, y, np.ones((3, 9)), FREQ)
    with pytest.raises(InputError, match=r"\[65.0\] MHz are not in the design"):
        beam.power([50.0, 65.0], np.array([[0.0, 0.0, 1.0]]))
    with pytest.raises(InputError, match="weights have shape"):
        StationBeam(IsotropicBeam(), x, y, np.ones((2, 9)), FREQ)


def test_make_beam_reads_design_nc(tmp_path, rng):
    x, y, p, q = _grid(5)
    w = rng.normal(size=(3, x.size))
    product = DesignProduct(freq_mhz=FREQ, weights=w, x_m=x, y_m=y,
                            kept=np.ones(x.size, bool), eta_max=np.full(3, np.nan), p=p, q=q,
                            layout="grid", size=5, spacing_m=1.5, optimizer="test")
    path = write_design(product, tmp_path / "design.nc")
    cfg = load_config(None, ["beam.kind=station", f"design.file={path}",
                             "beam.element=gaussian", "beam.theta_b_deg=30"])
    beam = make_beam(cfg)
    n = hemisphere(8).n
    direct = StationBeam(GaussianBeam(30.0, 75.0, 0.0), x, y, w, FREQ)
    np.testing.assert_allclose(beam.power(FREQ, n), direct.power(FREQ, n), rtol=1e-12)
    assert "station" in beam.label
    pruned = product.replace(kept=np.arange(x.size) % 2 == 0)
    only = StationBeam.from_design(pruned, IsotropicBeam(), kept_only=True)
    zen = only.power(FREQ, np.array([[0.0, 0.0, 1.0]]))[:, 0]
    np.testing.assert_allclose(zen, w[:, ::2].sum(axis=1) ** 2, rtol=1e-12)
