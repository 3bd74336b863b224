"""Benchmark: exact noise of 61 channels of the 13 x 13 array, and the design with the
sensitivity constraint against the old (unconstrained) design.

    OMP_NUM_THREADS=1 nice python benchmarks/bench_exact_noise.py [CONFIG] [--repeat N]

On the paper's example (models/paper_example.toml) it prints medians over ``--repeat`` runs,
interleaved in this process:

- the sky covariance C(k) of all channels (24 h mean Haslam sky through the LPDA element,
  the separable lag sum on the nside-32 hemisphere);
- the exact statistics (E[S_sky], tr(QRQR), noise factor, epsilon) of the pruned correlation
  paradigm (37 kept antennas), of the full DBF array and of the unpruned correlation paradigm
  (169 antennas), given C(k);
- the whole design (61 channels) with the default sensitivity constraint, downward sweep and
  weight penalty, against the old default (no constraint, upward sweep, no weight penalty),
  and their ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from eorinfer.config import load_config
from eorinfer.design import exact_noise as xn
from eorinfer.design.layouts import make_layout
from eorinfer.design.pruning import prune
from eorinfer.pipeline.assemble_design import element_beam, noise_inputs, run_design

REPO = Path(__file__).resolve().parents[1]
OLD = ["design.min_sky_efficiency=0.0", "design.sweep='up'", "design.weight_smoothness=0.0"]


def _time(fn: object) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(REPO / "models" / "paper_example.toml"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--design-repeat", type=int, default=2)
    args = ap.parse_args()
    cfg = load_config(args.config)
    layout = make_layout(cfg.array)
    freq = cfg.freqs.grid()
    element = element_beam(cfg)
    kept = np.asarray(prune(layout.p, layout.q, "greedy", order="paper").kept, bool)
    w = run_design(cfg, element=element).weights
    t_rcv = xn.receiver_temperature(cfg.noise.receiver_temperature_k, freq)
    cov = xn.sky_covariance_for(noise_inputs(cfg), layout, freq, element)
    timings: dict[str, list[float]] = {k: [] for k in ("sky covariance", "pruned correlation",
                                                       "full DBF", "unpruned correlation")}
    for _ in range(args.repeat):
        timings["sky covariance"].append(_time(
            lambda: xn.sky_covariance_for(noise_inputs(cfg), layout, freq, element)))
        timings["pruned correlation"].append(_time(
            lambda: xn.exact_noise_grid(layout.p, layout.q, w, cov, t_rcv, kept)))
        timings["full DBF"].append(_time(
            lambda: xn.exact_noise_grid(layout.p, layout.q, w, cov, t_rcv, None, "dbf")))
        timings["unpruned correlation"].append(_time(
            lambda: xn.exact_noise_grid(layout.p, layout.q, w, cov, t_rcv, None)))
    print(f"{len(freq)} channels, {layout.n_antennas} antennas ({int(kept.sum())} kept); "
          f"medians of {args.repeat}")
    for k, v in timings.items():
        print(f"  {k:22s} {statistics.median(v):8.3f} s")
    both = statistics.median(np.add(timings["sky covariance"], timings["pruned correlation"])
                             + np.asarray(timings["full DBF"]))
    print(f"  exact noise, both paradigms incl. the covariance: {both:.3f} s")
    new_t, old_t = [], []
    old_cfg = load_config(args.config, OLD)
    for _ in range(args.design_repeat):
        new_t.append(_time(lambda: run_design(cfg, element=element)))
        old_t.append(_time(lambda: run_design(old_cfg, element=element)))
    n, o = statistics.median(new_t), statistics.median(old_t)
    print(f"design of {len(freq)} channels: with the sensitivity constraint {n:.1f} s, old "
          f"(unconstrained, upward sweep) {o:.1f} s, ratio new / old {n / o:.2f} "
          f"(medians of {args.design_repeat})")


if __name__ == "__main__":
    main()
