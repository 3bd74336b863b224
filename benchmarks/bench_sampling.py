"""The sampler wrapper's cost: eorinfer's dynesty fit against plain dynesty, same problem.

The EDGES-like problem of issue #12: the bundled synthetic spectrum (``models/
measured_example.toml``: 120 channels in 51-99 MHz, flagged channels dropped), a 5-term LinLog
foreground and a flattened Gaussian, a given noise level, 9 sampled parameters. Side by side in
one process, with the same priors, live points, sampling method, stopping rule and seed:

- **baseline**: what a user writes without eorinfer: ``dynesty.NestedSampler`` with a
  hand-written numpy log-likelihood (LinLog basis matrix, the flattened-Gaussian formula,
  Gaussian noise) and a hand-written vectorised prior transform;
- **eorinfer**: the same problem through the package (``build_problem`` +
  ``samplers.from_config("dynesty", cfg.sampler)``), sampling all 9 parameters;
- **eorinfer, marginalised**: the five foreground coefficients integrated out analytically
  (``likelihood.marginalise_foreground = true``), 4 sampled parameters.

- **bilby** (where it runs): ``bilby.run_sampler(sampler="dynesty")`` with the same
  hand-written numpy log-likelihood in a ``bilby.core.likelihood.Likelihood`` (it reads the
  parameter dict), the same priors as bilby priors, the same ``nlive`` and ``dlogz``, the
  seed as ``rstate``; once per ``--bilby-sample`` method (default bilby's own ``rwalk``;
  bilby's default ``act-walk`` makes about 13x the calls here; bilby with dynesty >= 3 runs
  neither dynesty's ``rwalk`` nor ``bound="multi"``, so its call counts differ from plain
  dynesty's: the per-call CPU ratio is the wrapper cost).
  These runs come after all the others, so nothing bilby changes in the process can touch
  them. bilby is not a dependency of eorinfer (``pip install eorinfer[bench]``); bilby 2.8.2
  imports names that dynesty 3.2 removed (``dynesty.utils.apply_reflect``), so with dynesty
  3.2 the script prints why and skips bilby: run it where dynesty 3.1 is installed.

Before timing, the baseline log-likelihood is checked against eorinfer's at random prior draws
(largest difference printed), so the two runs sample the same posterior. Printed per run, as
medians over ``--repeat`` seeds: process CPU time, likelihood calls, CPU per call, ln Z, and
the CPU ratio to the baseline (issue targets: <= 1.05 for the full problem, <= 0.5 for the
marginalised one).

    python benchmarks/bench_sampling.py [--repeat 3] [--nlive 200] [--bilby-repeat N]
        [--bilby-sample act-walk rwalk] [--no-bilby]
"""

import argparse
import logging
import tempfile
import time
import tomllib
from functools import partial
from pathlib import Path

import dynesty
import numpy as np
from scipy.special import ndtri

from eorinfer.config import config_from_dict
from eorinfer.inference.priors import LogUniform, Normal, Uniform
from eorinfer.pipeline.measured_data import load_measured
from eorinfer.pipeline.problem import build_problem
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


def bilby_problem(problem, loglike):
    """The same problem as bilby objects: (likelihood, priors), with the hand-written ln L."""
    import bilby

    names = list(problem.priors.free_names)

    class HandWritten(bilby.core.likelihood.Likelihood):
        """The hand-written numpy log-likelihood on bilby's parameter dict (bilby 2.8's
        parameters-as-argument interface, without the deprecated per-call warnings)."""

        def log_likelihood(self, parameters=None):
            return loglike(np.array([parameters[n] for n in names]))

        def noise_log_likelihood(self):
            return 0.0  # so that bilby's ln Z (ln Bayes factor + this) is the plain ln Z

        def log_likelihood_ratio(self, parameters=None):
            return self.log_likelihood(parameters) - self.noise_log_likelihood()

    priors = bilby.core.prior.PriorDict()
    for name in names:
        prior = problem.priors.priors[name]
        if isinstance(prior, Uniform):
            priors[name] = bilby.core.prior.Uniform(prior.min, prior.max, name)
        elif isinstance(prior, LogUniform):
            priors[name] = bilby.core.prior.LogUniform(prior.min, prior.max, name)
        elif isinstance(prior, Normal):
            priors[name] = bilby.core.prior.Gaussian(prior.mean, prior.sd, name)
        else:
            raise SystemExit(f"bench_sampling: no bilby prior for {prior!r}")
    return HandWritten(), priors


def bilby_unavailable():
    """None where bilby's dynesty interface imports, else the reason it does not."""
    try:
        import bilby
        import dynesty

        bilby.core.utils.logger.setLevel(logging.WARNING)
        if hasattr(dynesty, "internal_samplers"):  # dynesty >= 3: bilby's dynesty-3 layer
            from bilby.core.sampler import dynesty3_utils  # noqa: F401
        return None
    except ImportError as exc:  # bilby missing, or built against another dynesty
        found = []
        for mod in ("bilby", "dynesty"):
            try:
                found.append(f"{mod} {__import__(mod).__version__}")
            except ImportError:
                found.append(f"{mod} not installed")
        return f"{exc} ({', '.join(found)})"


def bilby_run(problem, loglike, nlive, seed, sample):
    """bilby + dynesty on the same problem: (likelihood calls, ln Z)."""
    import bilby

    likelihood, priors = bilby_problem(problem, loglike)
    with tempfile.TemporaryDirectory(prefix="eorinfer-bench-bilby-") as out:
        res = bilby.run_sampler(likelihood, priors, sampler="dynesty", nlive=nlive,
                                sample=sample, dlogz=0.5, rstate=np.random.default_rng(seed),
                                outdir=out, label="bench", save=False, plot=False,
                                check_point=False, resume=False, print_method="interval-1e9")
    return int(res.num_likelihood_evaluations), float(res.log_evidence)


def eorinfer_run(problem, cfg, seed):
    """The same problem through the package's sampler factory: (likelihood calls, ln Z)."""
    res = from_config("dynesty", cfg.sampler).run(problem.likelihood, problem.priors, seed=seed)
    return int(res.meta.get("n_calls", 0)), float(res.logz)


def cpu_run(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="seeds per run (medians)")
    ap.add_argument("--nlive", type=int, default=200)
    ap.add_argument("--bilby-sample", nargs="+", default=["rwalk"],
                    help="bilby's dynesty sample methods to time (bilby's own; its default "
                    "act-walk makes about 13x the calls of rwalk here: slow)")
    ap.add_argument("--bilby-repeat", type=int, default=None,
                    help="seeds per bilby run (default --repeat; bilby is slow)")
    ap.add_argument("--no-bilby", action="store_true", help="skip the bilby baseline")
    args = ap.parse_args()
    why_not = "--no-bilby" if args.no_bilby else bilby_unavailable()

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

    n_bilby = args.repeat if args.bilby_repeat is None else min(args.bilby_repeat, args.repeat)
    for sample in args.bilby_sample if why_not is None else []:
        rows[f"bilby, {sample}"] = []
        for rep in range(n_bilby):  # after every other run: bilby cannot touch them
            seed = 100 + rep
            cfg = problem_config(args.nlive, seed, marginalise=False)
            data = load_measured(cfg)
            prob = build_problem(cfg, data)
            loglike, _ = plain_functions(prob, data)
            cpu, (calls, logz) = cpu_run(partial(bilby_run, prob, loglike, args.nlive, seed,
                                                 sample))
            rows[f"bilby, {sample}"].append((cpu, calls, logz))

    base_cpu = float(np.median([r[0] for r in rows["baseline"]]))
    base_call = base_cpu / float(np.median([r[1] for r in rows["baseline"]]))
    print(f"  medians over {args.repeat} seeds (process CPU time):")
    for name, runs in rows.items():
        cpu = float(np.median([r[0] for r in runs]))
        calls = float(np.median([r[1] for r in runs]))
        logz = float(np.median([r[2] for r in runs]))
        per_call = 1e6 * cpu / calls if calls else float("nan")
        target = {"eorinfer": " (target <= 1.05)",
                  "eorinfer, marginalised": " (target <= 0.5)"}.get(name, "")
        print(f"    {name:24s} CPU {cpu:7.2f} s, calls {calls:8.0f}, {per_call:6.1f} us/call, "
              f"ln Z {logz:9.2f}, CPU ratio to baseline {cpu / base_cpu:5.2f}, per call "
              f"{1e-6 * per_call / base_call:5.2f}{target}  (n={len(runs)})")
    if why_not is not None:
        print(f"    bilby baseline skipped: {why_not}")
    import dynesty

    print(f"    dynesty {dynesty.__version__}")


if __name__ == "__main__":
    main()
