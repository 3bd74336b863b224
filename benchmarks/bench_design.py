"""Benchmark: fast deterministic weight design against PSO (the paper's method).

    OMP_NUM_THREADS=1 python benchmarks/bench_design.py [CONFIG] [--pso-every K] [--workers N]

On the paper's example (models/paper_example.toml: 13 x 13, d = 1.5 m, 50-110 MHz, LPDA,
theta_b = 15 deg, nside 32) it prints, side by side in this process:

- the wall time of all channels by the fast optimiser, warm-started in frequency (the default
  coupling) and channel-independent (serial and in a process pool of ``--workers``);
- per channel (every K-th): PSO at its default budget (40 particles x 200 iterations, from the
  IDFT guess) against the fast optimiser: time ratio, objective ratio, and the time the fast
  optimiser needs to reach PSO's final objective. PSO runs twice: the package's seeded driver
  of the pyswarms backend (``eorinfer.design.pso.PSO``, the paper's method) and, as the real
  baseline a user would write, off-the-shelf ``pyswarms.single.GlobalBestPSO.optimize`` on
  the same objective with the same swarm, options, start cloud and iterations;
- medians of those ratios and the count of channels where fast <= PSO;
- the degree-3 and degree-7 log-polynomial residuals of the 24 h spectrum through the designed
  beam and through the element alone (Haslam sky, 45 N).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from eorinfer.config import load_config
from eorinfer.design.optimise import (
    LevenbergMarquardt,
    amplitude_lstsq,
    channel_residuals,
    idft_guess,
    solve_channel,
    solve_sequence,
)
from eorinfer.design.parallel import imap_channels
from eorinfer.design.pso import PSO
from eorinfer.pipeline.assemble_design import build_setup, chromaticity_check
from eorinfer.products.design import DesignProduct

REPO = Path(__file__).resolve().parents[1]


def time_to_reach(prob, target_cost):
    """Seconds (LS start + LM iterations) until the objective is <= target_cost."""
    t0 = time.perf_counter()
    x0 = amplitude_lstsq(prob)
    lm = LevenbergMarquardt(*channel_residuals(prob))
    first = lm.init(x0)
    if first.cost <= target_cost:
        return time.perf_counter() - t0
    for state in lm.iterate(first, 500):
        if state.cost <= target_cost:
            return time.perf_counter() - t0
    return float("nan")


def plain_pyswarms(prob, pso, guess, iterations, seed):
    """Off-the-shelf pyswarms GlobalBestPSO on the channel objective: (seconds, objective).

    The start cloud is the one :class:`~eorinfer.design.pso.PSO` draws for the same seed;
    pyswarms draws its velocities from numpy's global generator (saved and restored here).
    """
    from eorinfer.design.pso import _quiet_pyswarms  # pyswarms logs to ./report.log otherwise

    with _quiet_pyswarms():
        from pyswarms.single import GlobalBestPSO
    gen = np.random.default_rng(seed)
    scale = pso.spread * max(float(np.sqrt(np.mean(guess**2))), 1e-3)
    pos = guess + scale * gen.standard_normal((pso.n_particles, guess.size))
    pos[0] = guess
    saved = np.random.get_state()  # noqa: NPY002 - pyswarms uses the global generator
    np.random.seed(seed)  # noqa: NPY002 - local to this baseline, restored below
    try:
        t0 = time.perf_counter()
        with _quiet_pyswarms():
            opt = GlobalBestPSO(n_particles=pso.n_particles, dimensions=guess.size,
                                options=dict(pso.options), init_pos=pos)
            cost, _ = opt.optimize(prob.objective, iters=iterations, verbose=False)
        return time.perf_counter() - t0, float(cost)
    finally:
        np.random.set_state(saved)  # noqa: NPY002


def _solve(prob):
    return solve_channel(prob)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config", nargs="?", default=str(REPO / "models" / "paper_example.toml"))
    ap.add_argument("--pso-every", type=int, default=1, help="PSO on every K-th channel")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    cfg = load_config(args.config, args.overrides)
    t0 = time.perf_counter()
    setup = build_setup(cfg)
    t_setup = time.perf_counter() - t0
    f, probs = setup.freq_mhz, setup.problems
    print(f"config {args.config}: {f.size} channels {f.min():g}-{f.max():g} MHz, "
          f"{setup.layout.n_antennas} antennas, {setup.layout.n_free} free weights, "
          f"{len(setup.pixels.omega)} pixels (fold {setup.folded}); element "
          f"{setup.element.label}; setup {t_setup:.1f} s")

    t0 = time.perf_counter()
    warm = list(solve_sequence(probs, max_iterations=cfg.design.max_iterations))
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    indep = [solve_channel(p) for p in probs]
    t_ind = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(imap_channels(_solve, [(p,) for p in probs], workers=args.workers))
    t_pool = time.perf_counter() - t0
    print(f"fast, all {f.size} channels: warm_start {t_warm:.2f} s, independent serial "
          f"{t_ind:.2f} s, independent pool of {args.workers} {t_pool:.2f} s "
          "(target <= 120 s)")

    rows = []
    for i in range(0, f.size, args.pso_every):
        prob = probs[i]
        pso = PSO(prob, n_particles=cfg.design.pso_particles, c1=cfg.design.pso_c1,
                  c2=cfg.design.pso_c2, w=cfg.design.pso_w, spread=cfg.design.pso_spread)
        guess = idft_guess(prob)
        res = pso.run(guess, cfg.design.pso_iterations, rng=cfg.design.seed + i)
        t_plain, f_plain = plain_pyswarms(prob, pso, guess, cfg.design.pso_iterations,
                                          cfg.design.seed + i)
        fast = indep[i]
        reach = time_to_reach(prob, res.objective)
        rows.append((f[i], res.seconds, fast.seconds, res.objective, fast.objective,
                     warm[i].objective, reach, t_plain, f_plain,
                     time_to_reach(prob, f_plain)))
    print("freq_MHz  t_pso_s  t_fast_s  speedup  f_pso      f_fast     f_warm     "
          "f_fast/f_pso  t_reach_pso_s  speedup_at_equal_f  t_pyswarms_s  f_pyswarms  "
          "speedup_vs_pyswarms  at_equal_f")
    for r in rows:
        print(f"{r[0]:7.1f}  {r[1]:7.3f}  {r[2]:8.4f}  {r[1] / r[2]:7.1f}  {r[3]:.3e}  "
              f"{r[4]:.3e}  {r[5]:.3e}  {r[4] / r[3]:12.3e}  {r[6]:13.4f}  {r[1] / r[6]:8.1f}"
              f"  {r[7]:12.3f}  {r[8]:.3e}  {r[7] / r[2]:19.1f}  {r[7] / r[9]:10.1f}")
    a = np.array(rows)
    print(f"baseline, plain pyswarms GlobalBestPSO.optimize (same swarm and budget): median "
          f"t {np.median(a[:, 7]):.3f} s, speedup of fast {np.median(a[:, 7] / a[:, 2]):.1f}x, "
          f"at equal objective {np.nanmedian(a[:, 7] / a[:, 9]):.1f}x, objective ratio "
          f"fast/pyswarms {np.median(a[:, 4] / a[:, 8]):.3e}; package PSO driver / plain "
          f"pyswarms time {np.median(a[:, 1] / a[:, 7]):.2f}x")
    print(f"median over {len(rows)} channels: t_pso {np.median(a[:, 1]):.3f} s, t_fast "
          f"{np.median(a[:, 2]):.4f} s, speedup {np.median(a[:, 1] / a[:, 2]):.1f}x, "
          f"speedup at equal objective {np.nanmedian(a[:, 1] / a[:, 6]):.1f}x, "
          f"objective ratio fast/pso {np.median(a[:, 4] / a[:, 3]):.3e}")
    print(f"fast <= pso on {int(np.sum(a[:, 4] <= a[:, 3]))}/{len(rows)} channels; "
          f"warm <= pso on {int(np.sum(a[:, 5] <= a[:, 3]))}/{len(rows)}")

    dev = np.array([p.max_dev_db(s.theta, cfg.design.main_lobe_db) for p, s in zip(probs, warm)])
    ok = f[dev <= -40]
    print(f"worst deviation outside the main lobe (warm): {dev.max():.1f} dB at "
          f"{f[np.argmax(dev)]:g} MHz; highest channel within -40 dB: "
          f"{ok.max() if ok.size else None}")
    thetas = np.array([s.theta for s in warm])
    prod = DesignProduct(freq_mhz=f, weights=setup.layout.expand(thetas), x_m=setup.layout.x_m,
                         y_m=setup.layout.y_m, kept=np.ones(setup.layout.n_antennas, bool),
                         eta_max=np.full(f.size, np.nan))
    res = chromaticity_check(cfg, prod, setup.element)
    for deg in res["array"]:
        print(f"degree-{deg} residual rms of the 24 h spectrum: array "
              f"{res['array'][deg] * 1e3:.4g} mK, element alone {res['element'][deg] * 1e3:.4g}"
              f" mK ({res['sky']}, latitude {res['latitude_deg']:g})")


if __name__ == "__main__":
    main()
