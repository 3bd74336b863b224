"""The recovery study of docs/recovery.md: what the array buys in recovered-signal terms.

Runs :func:`eorinfer.pipeline.recovery_study.run_study` on a configuration (default the
paper's worked example) over a grid of cells and noise seeds, prints one line per cell and
writes the rows as JSON (``--out``) and a Markdown table (``--table``).

    python examples/recovery_study.py models/paper_example.toml --seeds 10
        --design chains/paper_example/design.nc --out /tmp/recovery.json   (one line)

``--grid`` picks the cells: ``headline`` (element / pruned array x uniform / varying-index
sky, log-polynomial degree 7, 24 h) or ``full`` (adds the full DBF design, degrees 5 and
LinLog 7 and a 4-bin LST-resolved fit). Every cell's numbers carry their seed count and how
many fits converged.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from eorinfer.config import config_from_dict, config_to_dict, load_config
from eorinfer.pipeline.recovery_study import StudyCell, run_study

VARYING = "brightness_latitude"


def grid(name: str) -> list[StudyCell]:
    """The cells of ``--grid``."""
    cells = [StudyCell(inst, sky, "logpoly", 7) for inst in ("element", "pruned")
             for sky in ("uniform", VARYING)]
    if name == "full":
        cells += [StudyCell("array", sky, "logpoly", 7) for sky in ("uniform", VARYING)]
        cells += [StudyCell("pruned", VARYING, "logpoly", 5),
                  StudyCell("pruned", VARYING, "linlog", 7),
                  StudyCell("pruned", VARYING, "logpoly", 7, lst_bins=4)]
    return cells


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table (bias in posterior sd, 68 % coverage, ln B)."""
    names = next((list(r["bias_sd"]) for r in rows if "bias_sd" in r), [])
    head = ["cell", *[f"bias/sd {p}" for p in names], *[f"cov68 {p}" for p in names],
            "ln B (16-84 %; largest error)", "converged"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "bias_sd" not in r:
            out.append(f"| {r['cell']} | " + " | ".join(["-"] * (len(head) - 2))
                       + f" | 0/{r['n_seeds']} |")
            continue
        cells = [r["cell"], *[f"{r['bias_sd'][p]:+.2f} +- {r['bias_sd_err'][p]:.2f}"
                              for p in names],
                 *[f"{r['coverage_68'][p]:.2f}" for p in names],
                 f"{r['ln_b']:.1f} ({r['ln_b_range'][0]:.1f}..{r['ln_b_range'][1]:.1f}; "
                 f"+-{r['ln_b_err_max']:.2f})",
                 f"{r['n_converged']}/{r['n_seeds']}"]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def figure(rows: list[dict], path: Path) -> None:
    """Bias in posterior sd per 21 cm parameter, one group of bars per cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = [r for r in rows if "bias_sd" in r]
    names = list(rows[0]["bias_sd"])
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    width = 0.8 / len(rows)
    for i, r in enumerate(rows):
        ax.bar(x + (i - (len(rows) - 1) / 2) * width, [r["bias_sd"][p] for p in names], width,
               label=f"{r['cell']} (ln B {r['ln_b']:.0f})")
    ax.axhspan(-1, 1, color="0.9", zorder=0)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x, names)
    ax.set_ylabel("(posterior mean - truth) / posterior sd")
    ax.set_title(f"recovered 21 cm parameters, mean over {rows[0]['n_seeds']} noise seeds")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the grid, write the rows."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default="models/paper_example.toml")
    ap.add_argument("--seeds", type=int, default=10, help="noise seeds per cell (>= 2)")
    ap.add_argument("--grid", choices=("headline", "full"), default="headline")
    ap.add_argument("--design", help="a design.nc of the configuration's array (else designed)")
    ap.add_argument("--only", default="", help="run only the cells whose label contains this "
                    "(e.g. 'pruned/')")
    ap.add_argument("--set", action="append", default=[], dest="overrides")
    ap.add_argument("--out", type=Path, help="write the rows as JSON here")
    ap.add_argument("--table", type=Path, help="write the Markdown table here")
    ap.add_argument("--figure", type=Path, help="draw the bias figure here")
    ap.add_argument("--plot", type=Path, help="only draw --figure from these rows (JSON)")
    args = ap.parse_args(argv)
    if args.plot:
        rows = json.loads(args.plot.read_text())
        figure(rows["rows"] if isinstance(rows, dict) else rows, args.figure)
        return 0
    cfg = load_config(args.config, overrides=["sampler.progress=false", *args.overrides])
    if args.design:
        cfg = config_from_dict(config_to_dict(cfg), [f'design.file="{args.design}"'])
    t0 = time.monotonic()
    cells = [c for c in grid(args.grid) if args.only in c.label]
    rows = run_study(cfg, cells, list(range(1, args.seeds + 1)),
                     log=lambda line: print(f"[{time.monotonic() - t0:6.0f} s] {line}",
                                            flush=True))
    text = table(rows) + ("\n\nln B: prior sensitivity not checked (no prior-width reruns); "
                          "its error is each seed's dynesty ln Z errors combined.")
    print(text)
    meta = {"config": args.config, "overrides": args.overrides, "seeds": args.seeds,
            "grid": args.grid, "wall_s": time.monotonic() - t0}
    if args.out:
        args.out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    if args.table:
        args.table.write_text(text + "\n")
    if args.figure:
        figure(rows, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
