"""The SBC rank-ECDF-difference figure draws the verdict's own simultaneous band."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from eorinfer.pipeline.sbc import ecdf_figures, run_sbc
from eorinfer.pipeline.sbc_files import write_sbc
from eorinfer.pipeline.sbc_ranks import SbcResult
from eorinfer.pipeline.sbc_verdict import sbc_verdict
from eorinfer.report.sbc_plots import (
    GID_DIFF,
    GID_LOWER,
    GID_UPPER,
    ecdf_band,
    rank_ecdf_figure,
)

PRIOR_SD, NOISE_SD, N_OBS = np.array([1.0, 3.0]), 0.7, 5


def _draw_prior(rng):
    return rng.normal(0.0, PRIOR_SD)


def _simulate(theta, rng):
    return theta[None, :] + NOISE_SD * rng.standard_normal((N_OBS, theta.size))


def _posterior(scale):
    """The exact conjugate posterior, its width times ``scale`` (1: calibrated)."""
    def post(y, rng):
        prec = 1 / PRIOR_SD**2 + N_OBS / NOISE_SD**2
        mean = (y.sum(axis=0) / NOISE_SD**2) / prec
        return mean + scale * np.sqrt(1 / prec) * rng.standard_normal((300, mean.size))
    return post


def _lines(fig):
    """gid -> (x, y) of every panel's lines, one dict per panel with lines."""
    panels = []
    for ax in fig.axes:
        got = {ln.get_gid(): (np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata()))
               for ln in ax.get_lines() if ln.get_gid()}
        if got:
            panels.append(got)
    return panels


@pytest.mark.parametrize("scale", [1.0, 0.6])
def test_figure_file_and_drawn_band_is_the_verdict_band(tmp_path, scale):
    res = run_sbc(_draw_prior, _simulate, _posterior(scale), 80, 7, param_names=("a", "b"),
                  n_post=40, sampler="exact")
    files = write_sbc([res], tmp_path)
    body = json.loads(files["json"].read_text())
    files.update(ecdf_figures([res], body["verdict"], tmp_path))
    assert files["ecdf_exact"] == tmp_path / "sbc_ecdf_exact.png"
    assert files["ecdf_exact"].stat().st_size > 1000

    # the table: ranks and the band's gamma as sbc.json stores them
    rows = body["verdict"]["rows"]
    gamma = rows[0]["ecdf_gamma"]
    ranks = np.array(body["ranks"]["exact"]["ranks"])
    n, n_post = ranks.shape[0], body["ranks"]["exact"]["n_post"]
    fig = rank_ecdf_figure({"a": ranks[:, 0], "b": ranks[:, 1]}, n_post, gamma)
    panels = _lines(fig)
    assert len(panels) == 2
    z = np.arange(1, n_post + 1) / (n_post + 1)
    for j, (lines, row) in enumerate(zip(panels, rows, strict=True)):
        x, lower = lines[GID_LOWER]
        _, upper = lines[GID_UPPER]
        _, diff = lines[GID_DIFF]
        np.testing.assert_allclose(x, z, rtol=0, atol=1e-15)
        # band edges: the binomial counts whose two-sided tail probability is >= gamma
        c_lo = np.rint((lower + z) * n).astype(int)
        c_hi = np.rint((upper + z) * n).astype(int)
        np.testing.assert_array_equal(c_lo, stats.binom.ppf(gamma / 2, n, z))
        assert np.all(stats.binom.sf(c_hi - 1, n, z) >= gamma / 2)
        assert np.all(stats.binom.sf(c_hi, n, z) < gamma / 2)
        # the ECDF difference is the ranks' and leaves the band exactly as the verdict says
        c_k = np.array([np.sum(ranks[:, j] < k) for k in range(1, n_post + 1)])
        np.testing.assert_allclose(diff, c_k / n - z, atol=1e-12)
        inside = bool(np.all((diff >= lower - 1e-12) & (diff <= upper + 1e-12)))
        assert inside == row["ecdf_inside_band"]
    if scale < 1:  # an overconfident posterior leaves the band (the test can fail)
        assert not any(r["ecdf_inside_band"] for r in rows)


def test_band_agrees_with_the_verdict_on_many_rank_sets():
    rng = np.random.default_rng(11)
    n, n_post = 30, 20
    for trial in range(60):
        # uniform ranks and ranks piled towards the middle or one edge
        u = rng.uniform(size=n) ** rng.choice([1.0, 0.6, 1.6])
        r = np.minimum((u * (n_post + 1)).astype(np.int64), n_post)
        res = SbcResult("s", ("p",), r[:, None], n_post, {}, np.zeros((n, 1)))
        row = sbc_verdict([res])["rows"][0]
        z, lower, upper = ecdf_band(n, n_post, row["ecdf_gamma"])
        c_k = np.searchsorted(np.sort(r), np.arange(1, n_post + 1), side="left")
        diff = c_k / n - z
        inside = bool(np.all((diff >= lower - 1e-12) & (diff <= upper + 1e-12)))
        assert inside == row["ecdf_inside_band"], trial


@pytest.mark.slow
def test_sbc_from_config_writes_the_figure_and_no_plots_does_not(tmp_path):
    # the package's own inference (dynesty on the fast mock of tests/pipeline), 2 draws
    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.sbc import sbc_from_config

    raw = json.loads(json.dumps(FAST_SBC))
    out = sbc_from_config(config_from_dict(raw), tmp_path / "plots", progress=False)
    fig_path = tmp_path / "plots" / "sbc_ecdf_dynesty.png"
    assert out["files"]["ecdf_dynesty"] == str(fig_path) and fig_path.stat().st_size > 1000
    body = json.loads((tmp_path / "plots" / "sbc.json").read_text())
    rows = body["verdict"]["rows"]
    ranks = np.array(body["ranks"]["dynesty"]["ranks"])
    n_post = body["ranks"]["dynesty"]["n_post"]
    panels = _lines(rank_ecdf_figure({r["parameter"]: ranks[:, j] for j, r in enumerate(rows)},
                                     n_post, rows[0]["ecdf_gamma"]))
    z, lower, upper = ecdf_band(ranks.shape[0], n_post, rows[0]["ecdf_gamma"])
    for lines, row in zip(panels, rows, strict=True):
        np.testing.assert_array_equal(lines[GID_LOWER][1], lower)
        np.testing.assert_array_equal(lines[GID_UPPER][1], upper)
        d = lines[GID_DIFF][1]
        assert bool(np.all((d >= lower - 1e-12) & (d <= upper + 1e-12))) == \
            row["ecdf_inside_band"]
    bare = sbc_from_config(config_from_dict(raw), tmp_path / "bare", progress=False,
                           plots=False)
    assert "ecdf_dynesty" not in bare["files"]
    assert not list((tmp_path / "bare").glob("*.png"))


#: the fast SBC configuration of tests/pipeline/test_sbc_pipeline.py, 2 draws of 20
FAST_SBC = {
    "name": "sbc_fig",
    "freqs": {"start_mhz": 50.0, "stop_mhz": 110.0, "step_mhz": 2.0},
    "sky": {"nside": 16},
    "beam": {"kind": "gaussian", "theta_b_deg": 20.0},
    "signal": {"model": "gaussian"},
    "foreground": {"model": "linlog", "degree": 4},
    "likelihood": {"marginalise_foreground": True},
    "noise": {"eta_max": 1.0},
    "observation": {"integration_days": 1.0},
    "priors": {"A": {"dist": "uniform", "min": -300.0, "max": -20.0},
               "nu0": {"dist": "uniform", "min": 60.0, "max": 95.0},
               "sigma": {"dist": "uniform", "min": 4.0, "max": 15.0},
               "b": {"dist": "fixed", "value": 0.0},
               "foreground": {"dist": "auto_foreground", "width": 1000.0}},
    "sbc": {"n": 2, "n_post": 20, "samplers": ["dynesty"],
            "sampler": {"dynesty": {"nlive": 60, "dlogz": 1.0}}},
}
