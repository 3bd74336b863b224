"""The paper's example fit, both samplers (target <= 5 minutes each on 2 cores).

models/paper_example.toml with, unless ``--design`` gives a pruned station design.nc, the
Gaussian theta_b = 15 deg target beam standing in for the station and eta_max = 2.5. Printed
per sampler: wall time, likelihood calls, smallest bulk ESS and ESS per second, ln Z, the
posterior trough (turning point C) against the injected one, and emcee against dynesty.

    python benchmarks/bench_fit.py [--design chains/paper_example/design_pruned.nc] [--out DIR]
"""

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from eorinfer.config import load_config
from eorinfer.inference.derived import trough
from eorinfer.pipeline.fit import fit
from eorinfer.pipeline.problem import make_signal

MODEL = Path(__file__).resolve().parents[1] / "models" / "paper_example.toml"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--design", default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    over = ["sampler.progress=false"]
    if args.design:
        over.append(f'design.file="{args.design}"')
    else:
        over += ['beam.kind="gaussian"', "beam.theta_b_deg=15.0", "noise.eta_max=2.5"]
    cfg = load_config(MODEL, over)
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_fit_"))
    results = fit(cfg, "both", out, force=True)
    comp = json.loads((out / "comparison.json").read_text())
    sig = make_signal(cfg)
    theta0 = sig.theta_from(cfg.signal.params)
    nu_true, t_true = trough(sig, theta0[None, :])
    print(f"paper example fit ({'station design' if args.design else 'Gaussian stand-in beam'}),"
          f" outputs in {out}")
    for name, res in results.items():
        run = comp["runs"][name]
        phi = res.equal_weight()
        full = np.tile(theta0, (phi.shape[0], 1))
        full[:, [sig.param_names.index(n) for n in res.param_names]] = phi
        nu_c, t_c = trough(sig, full)
        print(f"  {name:8s}: wall {run['wall_s']:7.1f} s (target <= 300 s), calls "
              f"{run['n_calls']}, min ESS {run['min_ess']:.0f}, ESS/s {run['ess_per_s']:.2f}"
              + (f", lnZ {res.logz:.2f} +- {res.logzerr:.2f}" if np.isfinite(res.logz) else "")
              + (f", converged={res.meta.get('converged')}" if name == "emcee" else ""))
        print(f"            trough C: nu = {np.median(nu_c):.1f} +- {np.std(nu_c):.1f} MHz "
              f"(input {nu_true[0]:.1f}), T = {np.median(t_c):.0f} +- {np.std(t_c):.0f} mK "
              f"(input {t_true[0]:.0f})")
    print(f"  emcee vs dynesty: max |d mean| / sd = {comp['max_dmean_over_sd']:.3f} "
          "(target < 0.2)")
    for row in comp["params"]:
        print(f"    {row['param']:5s} dmean/sd {row['dmean_over_sd']:+.3f}  sd ratio "
              f"{row['sd_ratio']:.3f}  KS {row['ks_distance']:.3f}")


if __name__ == "__main__":
    main()
