"""Corner-plot ranges from the posterior, titles with units that do not overlap, the prior
stated, and the injected signal on ``recovery.png``."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("corner")

from eorinfer.products.result import Result  # noqa: E402
from eorinfer.report.inference_plots import (  # noqa: E402
    corner_figure,
    corner_ranges,
    recovery_figure,
)

PRIORS = {"T0": {"dist": "loguniform", "min": 10.0, "max": 1e4},
          "zT": {"dist": "uniform", "min": 4.0, "max": 16.0},
          "dzT": {"dist": "uniform", "min": 0.5, "max": 6.0}}


def _result(sd: dict[str, float], weighted: bool, n: int = 4000, seed: int = 5) -> Result:
    """Gaussian posteriors of T0 (in log10), zT and dzT; dzT piles up at its lower prior edge.

    A weighted (nested-sampling-like) result also holds 500 dead points drawn from the whole
    prior with negligible weights, as a nested run does: the sample extent is the prior.
    """
    rng = np.random.default_rng(seed)
    log_t0 = rng.normal(3.0, sd["T0"], n)
    zt = rng.normal(9.0, sd["zT"], n)
    dzt = 0.5 + np.abs(rng.normal(0.0, sd["dzT"], n))
    w = rng.uniform(0.2, 1.0, n) if weighted else np.ones(n)
    if weighted:
        m = 500
        log_t0 = np.concatenate([rng.uniform(1.0, 4.0, m), log_t0])
        zt = np.concatenate([rng.uniform(4.0, 16.0, m), zt])
        dzt = np.concatenate([rng.uniform(0.5, 6.0, m), dzt])
        w = np.concatenate([np.full(m, 1e-12), w])
        n += m
    return Result(samples=np.column_stack([10 ** log_t0, zt, dzt]), weights=w / w.sum(),
                  log_likelihood=np.zeros(n), log_prior=np.zeros(n),
                  param_names=("T0", "zT", "dzT"), sampler="dynesty" if weighted else "emcee",
                  meta={"resolved_priors": PRIORS})


def _diagonal(fig) -> list:  # noqa: ANN001
    k = int(round(np.sqrt(len(fig.axes))))
    return [np.asarray(fig.axes).reshape(k, k)[i, i] for i in range(k)]


@pytest.mark.parametrize("weighted", [False, True])
def test_a_narrow_posterior_fills_its_panel_and_the_prior_is_stated(weighted):
    # sd below 1 % of the prior width: T0 0.02 dex of 3 dex, zT 0.1 of 12, dzT 0.04 of 5.5
    sd = {"T0": 0.02, "zT": 0.1, "dzT": 0.04}
    fig = corner_figure(_result(sd, weighted), {"T0": 1000.0, "zT": 9.0, "dzT": 0.5})
    diag = _diagonal(fig)
    widths = {"T0": 3.0, "zT": 12.0, "dzT": 5.5}  # prior widths in the plotted coordinates
    for ax, (name, width) in zip(diag, widths.items(), strict=True):
        lo, hi = ax.get_xlim()
        assert hi - lo < 0.5 * width, (name, lo, hi)
        # in fact the 0.1-99.9 % quantiles (+-3.1 sd of a Gaussian) widened by 15 %: ~8 sd
        assert hi - lo < 10 * sd[name], (name, lo, hi)
    for ax, centre, name in ((diag[0], 3.0, "T0"), (diag[1], 9.0, "zT")):
        lo, hi = ax.get_xlim()  # the posterior's bulk is inside
        assert lo < centre - 3 * sd[name] and hi > centre + 3 * sd[name]
    assert diag[2].get_xlim()[0] == pytest.approx(0.5)  # clipped to the prior's lower edge
    assert diag[0].get_xlim()[1] < 4.0  # log10 T0 within log10 of the prior's upper bound
    # units in the titles, the prior under each column
    titles = [ax.get_title() for ax in diag]
    assert "K" in titles[0] and "log" in titles[0]
    bottom = np.asarray(fig.axes).reshape(3, 3)[-1]
    assert "prior: 10 to 1e+04, log-uniform" in bottom[0].get_xlabel()
    assert "prior: 4 to 16" in bottom[1].get_xlabel()


@pytest.mark.parametrize("long_names", [False, True])
def test_titles_do_not_overlap_each_other_the_panels_or_the_caption(long_names):
    res = _result({"T0": 0.3, "zT": 2.0, "dzT": 1.0}, True)
    if long_names:  # long LaTeX labels and units: the titles must shrink to fit
        names = ("N_ion", "xi_UV", "N_lw")
        pri = dict(zip(names, PRIORS.values(), strict=True))
        res = Result(samples=res.samples * [1.0, 1.0, 1e3], weights=res.weights,
                     log_likelihood=res.log_likelihood, log_prior=res.log_prior,
                     param_names=names, sampler="dynesty",
                     meta={"resolved_priors": {**pri, "N_lw": {"dist": "uniform",
                                                               "min": 500.0,
                                                               "max": 6000.0}}})
    fig = corner_figure(res)
    renderer = fig.canvas.get_renderer()
    diag = _diagonal(fig)
    boxes = [ax.title.get_window_extent(renderer) for ax in diag]
    panels = [ax.get_window_extent(renderer) for ax in fig.axes  # the drawn ones
              if ax.get_visible() and ax.axison and ax.get_frame_on()]
    assert "photons/baryon" in diag[0].get_title() or not long_names
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)
        assert not any(a.overlaps(p) for p in panels)
    from matplotlib.text import Text

    assert "prior" in fig.get_suptitle()
    (caption,) = [t.get_window_extent(renderer) for t in fig.findobj(Text)
                  if t.get_text() == fig.get_suptitle()]
    assert all(caption.y0 >= b.y1 for b in boxes)
    assert caption.x0 >= 0 and caption.x1 <= fig.bbox.x1


def test_a_wide_posterior_is_clipped_to_the_prior():
    x = np.random.default_rng(2).uniform(4.0, 16.0, (5000, 1))  # the prior itself
    lo, hi = corner_ranges(x, np.ones(5000), [(4.0, 16.0)])[0]
    assert (lo, hi) == (4.0, 16.0)
    lo, hi = corner_ranges(x, np.ones(5000), [None])[0]  # unbounded: the margin shows
    assert lo < 4.0 - 1.5 and hi > 16.0 + 1.5


def test_recovery_marks_the_injected_signal_only_where_there_is_one():
    freq = np.linspace(50.0, 110.0, 61)
    signal = -150.0 * np.exp(-0.5 * ((freq - 78.0) / 8.0) ** 2)
    rng = np.random.default_rng(3)
    draws = {"emcee": {"model_mk": signal + rng.normal(0, 5, (50, 61)),
                       "residual_mk": signal + rng.normal(0, 20, (50, 61))}}
    fig = recovery_figure(draws, freq, signal, np.zeros(61))
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "injected signal"]
    assert len(lines) == 1
    np.testing.assert_array_equal(lines[0].get_ydata(), signal)
    assert "injected signal" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    bare = recovery_figure(draws, freq, None, np.zeros(61))
    assert not [ln for ln in bare.axes[0].get_lines() if ln.get_label() == "injected signal"]


def test_the_injected_value_is_always_on_the_axes():
    """A posterior far from the truth: the range widens to show the truth, within the prior."""
    from eorinfer.report.inference_plots import with_truths

    ranges = [(1.0, 2.0), (1.0, 2.0), (1.0, 2.0)]
    out = with_truths(ranges, [5.0, 1.5, None], [(0.0, 10.0), (0.0, 10.0), None])
    lo, hi = out[0]
    assert abs(lo - 0.8) < 1e-12 and abs(hi - 5.2) < 1e-12  # 5 % of the span 1..5 each side
    assert out[1] == (1.0, 2.0) and out[2] == (1.0, 2.0)
    # clipped to the prior: a truth on the prior edge stays the edge
    assert with_truths([(1.0, 2.0)], [10.0], [(0.0, 10.0)])[0][1] == 10.0
