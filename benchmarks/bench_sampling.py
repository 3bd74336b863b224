"""The sampler wrapper's cost: eorinfer's dynesty fit against plain dynesty, same problem.

The EDGES-like problem of issue #12: the bundled synthetic spectrum (``models/
measured_example.toml``: 120 channels in 51-99 MHz, flagged channels dropped), a 5-term LinLog
foreground and a flattened Gaussian, a given noise level, 9 sampled parameters. Side by side in
one process, with the same priors, live points, sampling method, stopping rule and seed:

- **baseline**: what a user writes without eorinfer: ``dynesty.NestedSampler`` with a
  hand-written numpy log-likelihood (LinLog basis matrix, the flattened-Gaussian formula,
  Gaussian noise) and a hand-written vectorised prior transform;
- **eorinfer**: the same problem through the package (``build_problem`` +
  ``samplers.from_config("dynesty", cfg)``), sampling all 9 parameters;
- **eorinfer, marginalised**: the five foreground coefficients integrated out analytically
  (``likelihood.marginalise_foreground = true``), 4 sampled parameters.

Before timing, the baseline log-likelihood is checked against eorinfer's at random prior draws
(largest difference printed), so the two runs sample the same posterior. Printed per run, as
medians over ``--repeat`` seeds: process CPU time, likelihood calls, CPU per call, ln Z, and
the CPU ratio to the baseline (issue targets: <= 1.05 for the full problem, <= 0.5 for the
marginalised one).

    python benchmarks/bench_sampling.py [--repeat 3] [--nlive 200]
"""

import argparse
import time
import tomllib
from functools import partial
from pathlib import Path

import dynesty
import numpy as np
from scipy.special import ndtri

from eorinfer.config import config_from_dict
from eorinfer.inference.build import build_problem
from eorinfer.inference.measured import load_measured
from eorinfer.inference.priors import LogUniform, Normal, Uniform
from eorinfer.samplers import from_config

MODEL = Path(__file__).resolve().parents[1] / "models" / "measured_example.toml"
SIGMA_K = 0.02


def problem_config(nlive: int, seed: int, marginalise: bool):
    """measured_example.toml with a given noise level and a LinLog foreground."""
    raw = tomllib.loads(MODEL.read_text())
    raw["priors"].pop("sigma0_k")
    raw["noise"] = {"model": "given", "sigma_k": SIGMA_K}
    raw["foreground"]["model"] = "linlog"
    raw["likelihood"]["marginalise_foreground"] = marginalise
    raw["sampler"] = {"name": "dynesty", "seed": seed, "progress": False,
                      "dynesty": {"nlive": nlive, "sample": "rwalk", "dlogz": 0.5}}
    return config_from_dict(raw, base_dir=MODEL.parent)


def plain_functions(problem, data):
    """The hand-written log-likelihood and prior transform of the same problem."""
    names = list(problem.priors.free_names)
    freq, t, sigma = (np.asarray(a, float) for a in (data.freq_mhz, data.t_k, data.sigma_k))
    fg = problem.sky_model.foreground
    x = freq / fg.ref_freq_mhz
    basis = (x ** fg.beta)[:, None] * np.vander(np.log(x), 5, increasing=True)
    i_sig = [names.index(n) for n in ("A", "nu0", "w", "tau_flat")]
    i_fg = [names.index(f"a{k}") for k in range(5)]
    norm = -0.5 * np.sum(np.log(2 * np.pi * sigma**2))
    inv_var = 1.0 / sigma**2

    def loglike(theta):
        amp, nu0, w, tau = theta[i_sig]
        flat = np.log(-np.log1p(0.5 * np.expm1(-tau)) / tau)
        big_b = 4.0 * ((freq - nu0) / w) ** 2 * flat
        t21 = 1e-3 * amp * np.expm1(-tau * np.exp(big_b)) / -np.expm1(-tau)
        r = t - basis @ theta[i_fg] - t21
        return norm - 0.5 * np.dot(r * r, inv_var)

    kinds = []
    for name in names:
        prior = problem.priors.priors[name]
        if isinstance(prior, Uniform):
            kinds.append(("u", prior.min, prior.max - prior.min))
        elif isinstance(prior, LogUniform):
            kinds.append(("l", np.log(prior.min), np.log(prior.max / prior.min)))
        elif isinstance(prior, Normal):
            kinds.append(("n", prior.mean, prior.sd))
        else:
            raise SystemExit(f"bench_sampling: no hand-written transform for {prior!r}")
    lo = np.array([k[1] for k in kinds])
    span = np.array([k[2] for k in kinds])
    is_log = np.array([k[0] == "l" for k in kinds])
    is_norm = np.array([k[0] == "n" for k in kinds])

    def prior_transform(u):
        v = np.where(is_norm, ndtri(np.clip(u, 1e-300, 1 - 1e-16)), u)
        out = lo + span * v
        out[is_log] = np.exp(out[is_log])
        return out

    return loglike, prior_transform


def plain_run(loglike, transform, ndim, nlive, seed):
    """Plain dynesty on the hand-written functions: (likelihood calls, ln Z)."""
    s = dynesty.NestedSampler(loglike, transform, ndim, nlive=nlive, sample="rwalk",
                              bound="multi", rstate=np.random.default_rng(seed))
    s.run_nested(dlogz=0.5, print_progress=False)
    return int(np.sum(s.results.ncall)), float(s.results.logz[-1])


def eorinfer_run(problem, cfg, seed):
    """The same problem through the package's sampler factory: (likelihood calls, ln Z)."""
    res = from_config("dynesty", cfg).run(problem.likelihood, problem.priors, seed=seed)
    return int(res.meta.get("n_calls", 0)), float(res.logz)


def cpu_run(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="seeds per run (medians)")
    ap.add_argument("--nlive", type=int, default=200)
    args = ap.parse_args()

    rows = {"baseline": [], "eorinfer": [], "eorinfer, marginalised": []}
    for rep in range(args.repeat):
        seed = 100 + rep
        cfg = problem_config(args.nlive, seed, marginalise=False)
        data = load_measured(cfg)
        prob = build_problem(cfg, data)
        loglike, transform = plain_functions(prob, data)
        if rep == 0:
            rng = np.random.default_rng(0)
            theta = prob.priors.rescale(rng.uniform(size=(200, prob.priors.ndim)))
            ours = prob.likelihood.log_likelihood(theta)
            theirs = np.array([loglike(th) for th in theta])
            diff = float(np.max(np.abs(ours - theirs)))
            u = rng.uniform(size=prob.priors.ndim)
            tdiff = float(np.max(np.abs(prob.priors.rescale(u[None, :])[0] - transform(u))))
            print(f"EDGES-like problem: {data.freq_mhz.size} channels, "
                  f"{prob.priors.ndim} parameters ({', '.join(prob.priors.free_names)}), "
                  f"nlive {args.nlive}, rwalk, dlogz 0.5")
            print(f"  same problem: max |ln L eorinfer - ln L hand-written| = {diff:.2e} over "
                  f"200 prior draws; prior transforms differ by {tdiff:.1e}")
            if diff > 1e-6 * max(1.0, float(np.max(np.abs(ours)))):
                raise SystemExit("bench_sampling: the baseline is not the same problem")

        cpu, (calls, logz) = cpu_run(partial(plain_run, loglike, transform, prob.priors.ndim,
                                             args.nlive, seed))
        rows["baseline"].append((cpu, calls, logz))
        cpu, (calls, logz) = cpu_run(partial(eorinfer_run, prob, cfg, seed))
        rows["eorinfer"].append((cpu, calls, logz))
        mcfg = problem_config(args.nlive, seed, marginalise=True)
        mprob = build_problem(mcfg, load_measured(mcfg))
        cpu, (calls, logz) = cpu_run(partial(eorinfer_run, mprob, mcfg, seed))
        rows["eorinfer, marginalised"].append((cpu, calls, logz))

    base_cpu = float(np.median([r[0] for r in rows["baseline"]]))
    print(f"  medians over {args.repeat} seeds (process CPU time):")
    for name, runs in rows.items():
        cpu = float(np.median([r[0] for r in runs]))
        calls = float(np.median([r[1] for r in runs]))
        logz = float(np.median([r[2] for r in runs]))
        per_call = 1e6 * cpu / calls if calls else float("nan")
        target = {"eorinfer": " (target <= 1.05)",
                  "eorinfer, marginalised": " (target <= 0.5)"}.get(name, "")
        print(f"    {name:24s} CPU {cpu:7.2f} s, calls {calls:8.0f}, {per_call:6.1f} us/call, "
              f"ln Z {logz:9.2f}, CPU ratio to baseline {cpu / base_cpu:5.2f}{target}")


if __name__ == "__main__":
    main()
