"""dynesty's replicate MC errors in arrays: the same procedure as dynesty's loop, and calibrated."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.results import mcse
from eorinfer.results.mcse import STATISTICS, batch_statistics, point_statistics
from eorinfer.samplers.dynesty import (
    dead_point_table,
    replicate_statistics,
    replicate_statistics_dynesty,
    run_strands,
)

SD = (0.1, 0.03)  # the Gaussian toy's sds; centred at 0.5 in the unit square


def _log_like(x: np.ndarray) -> float:
    return float(-0.5 * np.sum(((np.asarray(x) - 0.5) / np.array(SD)) ** 2))


def _static_run(seed: int, nlive: int = 60, relabel: int = 0, dlogz: float = 0.5):
    import dynesty
    from dynesty.results import Results

    s = dynesty.NestedSampler(_log_like, lambda u: u, 2, nlive=nlive,
                              rstate=np.random.default_rng(seed))
    s.run_nested(dlogz=dlogz, print_progress=False)
    if not relabel:
        return s.results
    d = s.results.asdict()
    d["samples_id"] = np.asarray(d["samples_id"]) + relabel
    return Results(d)


def _replicate_table(res, seed: int):
    """Our replicate and dynesty's ``resample_run`` for the same strands (dynesty's draw).

    Returns ((copies' ln L, live counts, point weights), (the same of dynesty's replicate)),
    the weights with expected volumes, summed over each point's copies.
    """
    from dynesty import utils as dyfunc

    logl = np.asarray(res["logl"], float)
    strand, lower, base = run_strands(res)
    g = np.random.default_rng(seed)  # dynesty's draw, repeated on a copy of its stream
    ids = np.flatnonzero(base)
    chosen = ids[g.integers(0, ids.size, size=ids.size)]
    counts = np.bincount(chosen, minlength=base.size)[None, :]
    last = np.zeros(base.size, np.int64)
    np.maximum.at(last, strand, np.arange(logl.size))
    end = np.zeros(logl.size, bool)
    end[last] = True
    alive = mcse._alive_counts(counts, np.searchsorted(logl, lower, side="right"), last,
                               logl.size)
    m = counts[:, strand]
    cell, live, _ = mcse.replicate_copies(m, alive, end)
    w = mcse._jittered_weights(logl, m, alive, end, None, 0.0)[0]
    rep, idx = dyfunc.resample_run(res, rstate=np.random.default_rng(seed), return_idx=True)
    w_dy = np.bincount(idx, weights=np.exp(np.asarray(rep["logwt"]) - np.max(rep["logwt"])),
                       minlength=logl.size)
    return ((logl[cell % logl.size], live, w),
            (np.asarray(rep["logl"]), np.asarray(rep["samples_n"]), w_dy / w_dy.sum()))


def test_the_replicate_copies_counts_and_weights_are_dynestys_for_the_same_strands():
    res = _static_run(3)
    for seed in (1, 2, 3):
        (ours_l, ours_n, ours_w), (dy_l, dy_n, dy_w) = _replicate_table(res, seed)
        np.testing.assert_array_equal(ours_l, dy_l)
        np.testing.assert_array_equal(ours_n, dy_n)  # the count-down at each strand's end too
        np.testing.assert_allclose(ours_w, dy_w, rtol=1e-9, atol=1e-15)


def test_batch_statistics_are_point_statistics_row_by_row():
    rng = np.random.default_rng(4)
    x = rng.standard_t(3, size=400)
    w = rng.exponential(size=(5, 400)) * (rng.random((5, 400)) < 0.6)  # zeros: points left out
    got = batch_statistics(x, w)
    for r in range(5):
        keep = w[r] > 0
        want = point_statistics(x[keep], w[r, keep])
        for k in STATISTICS:
            assert got[k][r] == pytest.approx(want[k], rel=1e-10, abs=1e-12), k


def _error_ratio_z(a: dict, b: dict) -> dict[str, float]:
    """z of ln(sd_a / sd_b) for each (parameter, statistic): the error-of-error from kurtosis."""
    out = {}
    for name in a:
        for k in STATISTICS:
            rel2 = 0.0
            for v in (a[name][k], b[name][k]):
                d = v - np.mean(v)
                kappa = np.mean(d**4) / np.mean(d**2) ** 2
                rel2 += (kappa - 1.0) / (4.0 * (v.size - 1))  # var of ln sd from R values
            out[f"{name}.{k}"] = float(np.log(np.std(a[name][k], ddof=1)
                                              / np.std(b[name][k], ddof=1)) / np.sqrt(rel2))
    return out


def test_array_replicates_give_dynestys_errors_within_their_error_of_error():
    res = _static_run(5, nlive=80)
    names = ("a", "b")
    ours = replicate_statistics(res, names, 200, 11)
    theirs = replicate_statistics_dynesty(res, names, 200, 12)
    z = _error_ratio_z(ours, theirs)
    assert max(abs(v) for v in z.values()) < 3.5, z


@pytest.mark.slow
def test_a_merged_run_keeps_each_runs_strands_apart_as_dynesty_does_when_relabelled():
    """dynesty joins the K runs' strands of the same label; relabelled, its errors are ours."""
    from dynesty import utils as dyfunc

    runs = [_static_run(k, nlive=60) for k in range(3)]
    merged = dyfunc.merge_runs(runs, print_progress=False)
    relabelled = dyfunc.merge_runs([_static_run(k, nlive=60, relabel=1000 * k)
                                    for k in range(3)], print_progress=False)
    _, _, run_id, _ = dead_point_table(merged, runs, False)
    names = ("a", "b")
    ours = replicate_statistics(merged, names, 200, 1, run_id=run_id)
    right = replicate_statistics_dynesty(relabelled, names, 200, 2)
    joined = replicate_statistics_dynesty(merged, names, 200, 3)
    z = _error_ratio_z(ours, right)
    assert max(abs(v) for v in z.values()) < 3.5, z
    # dynesty on the merged labels: 1/3 of the live points, errors 1.4-2.5x too large
    too_big = np.array([np.std(joined[n]["mean"]) / np.std(ours[n]["mean"]) for n in names])
    assert np.all(too_big > 1.3), too_big


@pytest.mark.slow
def test_replicate_errors_against_the_scatter_of_independent_runs_on_a_gaussian():
    """40 independent dynesty runs: sd over runs / mean quoted error, for the mean and sd.

    The bootstrap over strands alone (expected volumes) is calibrated (measured 0.93-1.10);
    the package's errors (volumes jittered as well, dynesty's procedure) are conservative
    here (0.65-0.78): never too small, and 1.3-1.5 times too large.
    """
    from eorinfer.samplers.dynesty import replicate_errors

    names = ("a", "b")
    est, boot, jit = [], [], []
    for seed in range(40):
        res = _static_run(seed, nlive=100, dlogz=0.1)
        w = np.exp(np.asarray(res["logwt"]) - np.max(res["logwt"]))
        x = np.asarray(res["samples"])
        est.append([[point_statistics(x[:, j], w)[k] for k in ("mean", "sd")] for j in range(2)])
        for out, flag in ((boot, False), (jit, True)):
            e = replicate_errors(res, names, 100, seed, jitter=flag)
            out.append([[e[n][k] for k in ("mean", "sd")] for n in names])
    scatter = np.std(est, axis=0, ddof=1)  # (parameter, statistic)
    r_boot, r_jit = scatter / np.mean(boot, axis=0), scatter / np.mean(jit, axis=0)
    assert np.all((r_boot > 0.8) & (r_boot < 1.25)), r_boot
    assert np.all((r_jit > 0.5) & (r_jit < 1.0)), r_jit
