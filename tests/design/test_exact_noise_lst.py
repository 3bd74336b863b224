"""The default exact noise is that of a 24 h average: Monte Carlo of voltages drawn per LST.

A 3 x 3 grid at latitude -30 deg (the Galactic centre passes near the zenith, so the sky power
swings strongly over the day), one channel, the default sky, a dipole element and the default
receiver noise. Each simulated day draws one complex Gaussian voltage vector at each of 96 LST
instants (offset from the 24 bins of the default), v_t ~ CN(0, R_t + T_rcv I) with R_t the
direct-sum covariance of the sky at that LST, and averages the array output over the day. The
variance of that average times the number of instants is the per-sample variance the exact
noise factor describes; the 24 h mean-sky shortcut (``design.noise_lst_bins = 0``) misses it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.design import exact_noise as xn
from eorinfer.design.correlation import correlation_weights
from eorinfer.design.layouts import make_layout
from eorinfer.design.pruned import design_noise
from eorinfer.design.pruning import prune
from eorinfer.geometry import hemisphere
from eorinfer.pipeline.assemble_design import element_beam, noise_inputs
from eorinfer.sky.factory import make_sky

FREQ = np.array([80.0])
N_INSTANTS = 96  # LST instants per simulated day
N_DAYS = 8000


@pytest.fixture(scope="module")
def station():
    cfg = load_config(None, ["array.size=3", "design.nside=8", "beam.element='dipole'",
                             "site.latitude_deg=-30.0"])
    layout = make_layout(cfg.array)
    w = np.exp(-(layout.p**2 + layout.q**2) / 8.0)[None, :]
    kept = np.asarray(prune(layout.p, layout.q, "greedy").kept, bool)
    return cfg, layout, w, kept


def _per_lst_covariances(cfg, layout) -> np.ndarray:  # noqa: ANN001
    """R_t of one channel at N_INSTANTS LSTs, shape (N_INSTANTS, n_ant, n_ant), K (direct sum,
    not the lag form the design uses for grids)."""
    sky, hemi = make_sky(cfg.sky), hemisphere(cfg.design.nside)
    t_eq = sky.temperature(FREQ)
    g2 = element_beam(cfg).power(FREQ, hemi.n)
    lst = 2 * np.pi * (np.arange(N_INSTANTS) + 0.25) / N_INSTANTS
    return np.stack([xn.position_covariance(layout.x_m, layout.y_m, FREQ, hemi.n, g2,
                                            xn.horizon_sky_lst(t_eq, sky.nside, hemi.n,
                                                               cfg.site.latitude_deg, t),
                                            hemi.domega_sr)[0] for t in lst])


def _monte_carlo(r_t: np.ndarray, q_mat: np.ndarray, t_rcv: float,
                 seed: int) -> tuple[float, float, float, float]:
    """Day averages of v^H Q v: (E[S_sky], its MC sd, per-sample variance, its MC sd).

    v = L z with L L^H = R_t + T_rcv I and z ~ CN(0, I), in real form: [Re v; Im v] =
    L_r [x; y] / sqrt(2) with x, y ~ N(0, I), and for a real symmetric Q
    v^H Q v = [Re v; Im v]^T diag(Q, Q) [Re v; Im v].
    """
    rng = np.random.default_rng(seed)
    n_ant = r_t.shape[1]
    q2 = np.kron(np.eye(2), q_mat)
    day = np.zeros(N_DAYS)
    for r in r_t:
        chol = np.linalg.cholesky(r + t_rcv * np.eye(n_ant))
        l_r = np.block([[chol.real, -chol.imag], [chol.imag, chol.real]]) / np.sqrt(2.0)
        x = rng.standard_normal((2 * n_ant, N_DAYS))
        # einsum's own loops, not BLAS: small products stall on a threaded BLAS under load
        day += np.einsum("id,id->d", x, np.einsum("ij,jd->id", l_r.T @ q2 @ l_r, x)) \
            / N_INSTANTS
    dev2 = (day - day.mean()) ** 2
    e_sky = day.mean() - t_rcv * np.trace(q_mat)  # the known receiver bias removed
    return (e_sky, day.std() / np.sqrt(N_DAYS), N_INSTANTS * dev2.mean(),
            N_INSTANTS * dev2.std() / np.sqrt(N_DAYS))


@pytest.mark.parametrize("paradigm", ["dbf", "correlation"])
def test_default_exact_noise_is_the_monte_carlo_of_a_24h_average(station, paradigm):
    cfg, layout, w, kept = station
    assert cfg.design.noise_lst_bins > 0  # the per-LST figure is the default
    t_rcv = float(xn.receiver_temperature(cfg.noise.receiver_temperature_k, FREQ)[0])
    exact = xn.exact_noise_for(layout, w, kept, xn.sky_covariance_for(
        noise_inputs(cfg), layout, FREQ, n_lst=cfg.design.noise_lst_bins), t_rcv, paradigm)
    used = design_noise(noise_inputs(cfg), layout, w, kept, FREQ)  # what the design product carries
    key = "noise_factor" if paradigm == "correlation" else "noise_factor_dbf"
    np.testing.assert_allclose(used[key], exact.noise_factor, rtol=1e-12)

    q_mat = (correlation_weights(layout.p, layout.q, w[0], kept) if paradigm == "correlation"
             else np.outer(w[0], w[0]))
    assert np.isrealobj(q_mat) and np.allclose(q_mat, q_mat.T)
    e_mc, e_sd, var_mc, var_sd = _monte_carlo(_per_lst_covariances(cfg, layout), q_mat,
                                              t_rcv, seed=11)
    print(f"{paradigm}: E[S_sky] {exact.e_sky[0]:.2f} vs MC {e_mc:.2f} +- {e_sd:.2f} K; "
          f"Var {exact.variance[0]:.4g} vs MC {var_mc:.4g} +- {var_sd:.2g} K^2")
    assert abs(exact.e_sky[0] - e_mc) < 5 * e_sd
    assert abs(exact.variance[0] - var_mc) < 5 * var_sd
    # the 24 h mean-sky shortcut misses the daily swing of the sky power by more than 5 sd
    mean_sky = dataclasses.replace(cfg, design=dataclasses.replace(cfg.design,
                                                                   noise_lst_bins=0))
    mean_cov = xn.sky_covariance_for(noise_inputs(mean_sky), layout, FREQ)
    short = xn.exact_noise_for(layout, w, kept, mean_cov, t_rcv, paradigm)
    print(f"{paradigm}: 24 h mean-sky Var {short.variance[0]:.4g} K^2")
    assert var_mc - short.variance[0] > 5 * var_sd
