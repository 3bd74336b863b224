"""The paper example with every check: both samplers to convergence, the referee, the verdicts.

models/paper_example.toml with the Gaussian theta_b = 15 deg target beam standing in for the
station and eta_max = 2.5 (as benchmarks/bench_fit.py). Printed: per sampler the wall time,
likelihood calls, smallest (bulk, tail) ESS and ESS per second, the convergence verdict,
sd(dzT) and P(dzT > 2.2); the referee's cost, Pareto k, ln Z and the same figures; every
agreement verdict; the total wall time against the 5-minute target; and the mean cost of one
likelihood call. ``--emcee-wall`` caps emcee's wall time (its verdict then says whether it
converged in that time).

First, the cost of one emcee step of the 4 ensembles x 32 walkers with DE moves (the paper
example's setting), median of ``--repeats`` timings taken alternately in this process:

- baseline: what a user would write, 4 plain ``emcee.EnsembleSampler`` (vectorize=True) with
  the same DE (80 %) / snooker (20 %) moves, one after another, on a hand-written vectorised
  numpy log-probability (box prior in ln-coordinates for the log-uniform parameters, the fixed
  parameters inserted, the same marginal-likelihood object);
- eorinfer: ``EmceeSampler(..., until_converged=False)`` for the same number of steps, its
  run time (start and final checkpoint-free bookkeeping included) per step.

``--step-only`` prints only that.

The fit runs dynesty and the referee in a second process beside emcee when two cores are
usable (``sampler.concurrent``); ``--serial`` runs them one after another.

Run it with this tree's package first on the path (``PYTHONPATH=.``): a script's own folder,
not the current one, heads ``sys.path``, so without it the installed eorinfer runs.

``--independence S`` sets ``sampler.emcee.independence`` (default: the model's, 0.2 in
``models/paper_example.toml``; 0 turns the move off); ``--seed N`` sets ``sampler.seed``.

    PYTHONPATH=. python benchmarks/bench_certified.py [--emcee-wall 200] [--out DIR]
        [--step-only] [--independence 0.2] [--seed 42] [--serial] [--set KEY=VALUE ...]
"""

import argparse
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from eorinfer.config import load_config
from eorinfer.pipeline.fit import concurrent_plan, fit
from eorinfer.pipeline.observed_data import mock_data
from eorinfer.pipeline.problem import build_problem
from eorinfer.products.result_io import read_result

MODEL = Path(__file__).resolve().parents[1] / "models" / "paper_example.toml"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "haslam408_nside64.fits"


def _cpu():
    """CPU seconds of this process and of its finished children (the fit's second process)."""
    use = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    return sum(u.ru_utime + u.ru_stime for u in use)


def _tail(res, name="dzT", cut=2.2):
    j = res.param_names.index(name)
    x, w = res.samples[:, j], res.weights
    m = np.sum(w * x)
    return float(np.sqrt(np.sum(w * (x - m) ** 2))), float(np.sum(w[x > cut]))


def _baseline_logp(prob):
    """The hand-written vectorised log-probability in walker coordinates (ln x for log-uniform)."""
    pri = prob.priors
    mask = pri.log_uniform_mask
    b = pri.bounds()
    lo = np.where(mask, np.log(b[:, 0]), b[:, 0])
    hi = np.where(mask, np.log(b[:, 1]), b[:, 1])
    template = pri.full(np.mean(b, axis=1))
    idx = [pri.names.index(n) for n in pri.free_names]
    like = prob.likelihood.log_likelihood

    def logp(y):
        out = np.full(y.shape[0], -np.inf)
        inside = np.all((y >= lo) & (y <= hi), axis=1)
        if inside.any():
            full = np.tile(template, (int(inside.sum()), 1))
            full[:, idx] = np.where(mask, np.exp(y[inside]), y[inside])
            out[inside] = like(full)
        return out

    return logp, mask


def step_bench(prob, steps=300, repeats=5, walkers=32, ensembles=4):
    """Seconds per step (all ensembles) of the baseline and of EmceeSampler; prints both."""
    import emcee

    from eorinfer.samplers.emcee import EmceeSampler

    logp, mask = _baseline_logp(prob)
    rng = np.random.default_rng(1)
    start = prob.priors.sample(walkers * ensembles, rng)
    start[:, mask] = np.log(start[:, mask])
    base, ours = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(ensembles):
            moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
            s = emcee.EnsembleSampler(walkers, prob.priors.ndim, logp, vectorize=True,
                                      moves=moves)
            s.run_mcmc(start[k * walkers:(k + 1) * walkers], steps)
        base.append(((time.perf_counter() - t0) / steps, (time.process_time() - c0) / steps))
        t0, c0 = time.perf_counter(), time.process_time()
        EmceeSampler(walkers=walkers, ensembles=ensembles, steps=steps, moves="de",
                     until_converged=False).run(prob.likelihood, prob.priors, seed=1)
        ours.append(((time.perf_counter() - t0) / steps, (time.process_time() - c0) / steps))
    (b, bc), (o, oc) = np.median(base, axis=0), np.median(ours, axis=0)
    print(f"  one emcee step, {ensembles} ensembles x {walkers} walkers, DE moves ({steps} "
          f"steps, median of {repeats}): plain emcee + numpy log-prob {1e3 * b:.2f} ms wall / "
          f"{1e3 * bc:.2f} ms CPU, eorinfer {1e3 * o:.2f} ms wall / {1e3 * oc:.2f} ms CPU; "
          f"ratio eorinfer / plain {o / b:.2f} wall, {oc / bc:.2f} CPU")
    return b, o


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--emcee-wall", type=float, default=200.0)
    ap.add_argument("--haslam", default=str(SHARED))
    ap.add_argument("--out", default=None)
    ap.add_argument("--step-only", action="store_true")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--independence", type=float, default=None,
                    help="sampler.emcee.independence (share of independence MH steps; "
                         "default: the model's)")
    ap.add_argument("--seed", type=int, default=None, help="sampler.seed (default: the model's)")
    ap.add_argument("--serial", action="store_true",
                    help="sampler.concurrent = false: the samplers one after another")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="any further configuration override")
    args = ap.parse_args()
    over = ["sampler.progress=false", 'beam.kind="gaussian"', "beam.theta_b_deg=15.0",
            "noise.eta_max=2.5", f'sky.map="{args.haslam}"',
            f"sampler.emcee.max_wall_s={args.emcee_wall}", "sampler.emcee.steps=200000"]
    if args.independence is not None:
        over.append(f"sampler.emcee.independence={args.independence}")
    if args.seed is not None:
        over.append(f"sampler.seed={args.seed}")
    if args.serial:
        over.append("sampler.concurrent=false")
    over += args.set
    cfg = load_config(MODEL, over)
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_certified_"))
    prob = build_problem(cfg, mock_data(cfg))
    x = prob.priors.sample(200, np.random.default_rng(0))
    full = prob.priors.full(x)
    t0 = time.perf_counter()
    for row in full:
        prob.likelihood.log_likelihood(row)
    per_call = (time.perf_counter() - t0) / len(full)
    step_bench(prob, steps=args.steps)
    if args.step_only:
        return
    load0 = os.getloadavg()
    t0, c0 = time.perf_counter(), _cpu()
    fit(cfg, "both", out, force=True, plots=False)
    total, cpu = time.perf_counter() - t0, _cpu() - c0
    load1 = os.getloadavg()
    ver = json.loads((out / "verdicts.json").read_text())
    print(f"paper example, Gaussian stand-in beam; outputs in {out}")
    print(f"  one likelihood call: {1e6 * per_call:.0f} us (median machine load applies)")
    for name in ("emcee", "dynesty", "referee"):
        res = read_result(out / f"{name}.nc")
        per = res.meta["convergence"]["per_parameter"]
        bulk = min(d["ess_bulk"] for d in per.values())
        tail = min(d["ess_tail"] for d in per.values())
        wall = res.meta["wall_s"]
        sd, p = _tail(res)
        extra = (f", ln Z {res.logz:.2f} +- {res.logzerr:.2f}" if np.isfinite(res.logz) else "")
        if name == "referee":
            extra += f", Pareto k {res.meta['pareto_k']:.2f}"
        if name == "emcee":
            extra += (f", {res.meta['n_steps']} steps x {res.meta['ensembles']} ensembles, "
                      f"tau_max {res.meta['convergence']['tau_max']:.0f}, acceptance "
                      f"{res.meta['acceptance']:.3f}; reasons: "
                      f"{res.meta['convergence']['reasons']}")
        print(f"  {name:8s}: wall {wall:7.1f} s, calls {res.meta['n_calls']}, min ESS bulk "
              f"{bulk:.0f} / tail {tail:.0f}, ESS/s {min(bulk, tail) / wall:.2f}, converged="
              f"{res.meta['converged']}{extra}")
        print(f"            sd(dzT) = {sd:.3f}, P(dzT > 2.2) = {100 * p:.2f} %")
    for line in ver["lines"]:
        print("  " + line)
    side = ("dynesty + referee in a second process beside emcee"
            if concurrent_plan(cfg, ("emcee", "dynesty"), None) else "one after another")
    print(f"  total (both samplers + referee, {side}): {total:.0f} s wall, {cpu:.0f} s CPU "
          f"(this process and its children); load average {load0[0]:.1f} before, "
          f"{load1[0]:.1f} after (target <= 300 s wall on 2 cores)")


if __name__ == "__main__":
    main()
