"""The design trade-off frontier: beam fidelity against exact noise against the 24 h residual.

    OMP_NUM_THREADS=1 nice python benchmarks/bench_frontier.py [CONFIG] [--theta 15 20 25]
        [--smooth 0 1e-8 1e-7 1e-6 1e-5] [--eps 1.3 1.5] [--out DIR]

For each target width theta_b and each setting of the design knobs -- the weight penalty
``design.weight_smoothness`` (at the default sensitivity floor) and sensitivity floors
``design.min_sky_efficiency`` above what the benign solution reaches by itself (at the
default weight penalty) -- the weights of every channel of CONFIG (default the
paper's example: 13 x 13, d = 1.5 m, 50-110 MHz, LPDA element, Haslam sky, 45 N) are
designed and the following are printed as a markdown table and written to
``frontier.json`` and ``frontier.png`` in ``--out``:

- the worst deviation from the target outside the main lobe over all channels (dB);
- the smallest sky efficiency epsilon and the largest exact noise factor of the pruned
  correlation paradigm (receiver noise ``noise.receiver_temperature_k`` included), the largest
  DBF noise factor, and the largest Appendix eta_max beside them;
- the degree-7 log-polynomial residual rms of the simulated 24 h spectrum (mK);
- the largest channel-to-channel weight change and the design wall time.

The first row of each theta_b is the unconstrained design as it was before the sensitivity
constraint (``min_sky_efficiency = 0``, upward sweep, no weight penalty): the old default.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from eorinfer.config import load_config
from eorinfer.pipeline.assemble_design import chromaticity_check, element_beam, run_design

REPO = Path(__file__).resolve().parents[1]
OLD = ["design.min_sky_efficiency=0.0", "design.sweep='up'", "design.weight_smoothness=0.0"]


def one(config: str, theta: float, extra: list[str], element: object) -> dict:
    cfg = load_config(config, [f"design.theta_b_deg={theta}"] + extra)
    t0 = time.perf_counter()
    prod = run_design(cfg, element=element)
    secs = time.perf_counter() - t0
    res = chromaticity_check(cfg, prod, element, degrees=(7,))
    eps = np.asarray(prod.sky_efficiency)
    return {"theta_b_deg": theta, "settings": extra,
            "min_sky_efficiency": cfg.design.min_sky_efficiency,
            "weight_smoothness": cfg.design.weight_smoothness,
            "objective_max": float(np.max(prod.objective)),
            "objective_50mhz": float(prod.objective[0]),
            "max_dev_db_worst": float(np.max(prod.max_dev_db)),
            "sky_efficiency_min": float(eps.min()),
            "sky_efficiency_min_mhz": float(prod.freq_mhz[np.argmin(eps)]),
            "noise_factor_max": float(np.max(prod.noise_factor)),
            "noise_factor_dbf_max": float(np.max(prod.noise_factor_dbf)),
            "eta_max_max": float(np.max(prod.eta_max)),
            "residual7_mk": 1e3 * float(res["array"]["7"]),
            "element_residual7_mk": 1e3 * float(res["element"]["7"]),
            "weight_change_max": float(np.max(prod.weight_change)),
            "design_s": secs,
            "per_channel": {"freq_mhz": prod.freq_mhz.tolist(),
                            "sky_efficiency": eps.tolist(),
                            "noise_factor": np.asarray(prod.noise_factor).tolist(),
                            "eta_max": np.asarray(prod.eta_max).tolist(),
                            "max_dev_db": np.asarray(prod.max_dev_db).tolist()}}


def figure(rows: list[dict], path: Path, default: tuple[float, float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for theta in sorted({r["theta_b_deg"] for r in rows}):
        sel = [r for r in rows if r["theta_b_deg"] == theta]
        x = [r["noise_factor_max"] for r in sel]
        ax1.plot(x, [r["max_dev_db_worst"] for r in sel], "o-", label=f"theta_b = {theta:g} deg")
        ax2.plot(x, [r["residual7_mk"] for r in sel], "o-", label=f"theta_b = {theta:g} deg")
        for r in sel:
            tag = "old" if r["settings"] == OLD else (
                f"nu {r['weight_smoothness']:g}" if "weight_smoothness" in r["settings"][0]
                else f"eps {r['min_sky_efficiency']:g}")
            ax1.annotate(tag, (r["noise_factor_max"], r["max_dev_db_worst"]), fontsize=7)
            if r["settings"] != OLD and np.isclose(r["min_sky_efficiency"], default[0]) \
                    and np.isclose(r["weight_smoothness"], default[1]) and theta == 15:
                ax1.plot(r["noise_factor_max"], r["max_dev_db_worst"], "k*", ms=14,
                         label="default")
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_xlabel("largest exact noise factor (pruned correlation paradigm)")
        ax.legend(fontsize=8)
    ax1.set_ylabel("worst deviation outside the main lobe [dB]")
    ax2.set_ylabel("degree-7 residual rms of the 24 h spectrum [mK]")
    ax2.set_yscale("log")
    fig.suptitle("13 x 13, d = 1.5 m, 50-110 MHz: labels are the design knobs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(REPO / "models" / "paper_example.toml"))
    ap.add_argument("--theta", type=float, nargs="+", default=[15.0, 20.0, 25.0])
    ap.add_argument("--smooth", type=float, nargs="+", default=[0.0, 1e-8, 1e-7, 1e-6, 1e-5])
    ap.add_argument("--eps", type=float, nargs="+", default=[1.3, 1.5])
    ap.add_argument("--out", default="frontier")
    ap.add_argument("--set", action="append", default=[], help="extra config overrides")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    element = element_beam(load_config(args.config))
    rows = []
    print("| theta_b | knobs | worst dev [dB] | f(50 MHz) [sr] | min eps (MHz) | max noise "
          "factor | max DBF factor | max eta_max | deg-7 residual [mK] | max dw | design [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for theta in args.theta:
        knobs = [OLD] + [[f"design.weight_smoothness={v}"] for v in args.smooth] + [
            [f"design.min_sky_efficiency={e}"] for e in args.eps]
        for extra in knobs:
            r = one(args.config, theta, extra + args.set, element)
            rows.append(r)
            knob = "old (eps 0, up, nu 0)" if extra == OLD else (
                f"eps >= {r['min_sky_efficiency']:g}, nu = {r['weight_smoothness']:g}")
            print(f"| {theta:g} | {knob} | {r['max_dev_db_worst']:.1f} | "
                  f"{r['objective_50mhz']:.2g} | "
                  f"{r['sky_efficiency_min']:.3g} ({r['sky_efficiency_min_mhz']:g}) | "
                  f"{r['noise_factor_max']:.3g} | {r['noise_factor_dbf_max']:.3g} | "
                  f"{r['eta_max_max']:.3g} | {r['residual7_mk']:.3g} | "
                  f"{r['weight_change_max']:.3g} | {r['design_s']:.0f} |", flush=True)
            (out / "frontier.json").write_text(json.dumps(rows, indent=1))
    d = load_config(args.config).design
    figure(rows, out / "frontier.png", (d.min_sky_efficiency, d.weight_smoothness))
    print(f"wrote {out / 'frontier.json'} and {out / 'frontier.png'}")


if __name__ == "__main__":
    main()
