"""``eorinfer tolerance [CONFIG] [--out DIR] [--set k=v ...] [--json] [--force]``.

Monte Carlo of instrument errors (per-antenna gain amplitude and phase, cable lengths,
element-pattern perturbations, and the calibration of the measured spectrum) propagated
through the drift-scan simulator and a maximum-likelihood fit to the bias of the recovered
21 cm parameters (:mod:`eorinfer.pipeline.tolerance`). Writes ``tolerance.csv`` (one row per
draw), ``tolerance_summary.csv``, ``tolerance.json``, ``tolerance.png`` and
``config_complete.toml`` into ``--out`` (default ``chains/<name>/tolerance``). Finished draws
are checkpointed in ``tolerance_checkpoint.json``; running the same command again resumes.
Without CONFIG it studies the quick-start analysis (what ``eorinfer config`` prints).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eorinfer.cli.common import (
    add_command_arguments,
    claim,
    config_from_args,
    log,
    print_json,
)
from eorinfer.utils.outdir import default_outdir


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``tolerance`` sub-command."""
    parser = subparsers.add_parser(
        "tolerance", help="instrument-error Monte Carlo: bias of the recovered signal",
        description="Propagate per-antenna gain, phase, cable-length and element-pattern "
                    "errors (and the spectrum's calibration error) through the simulator and "
                    "the fit; report the bias of the 21 cm parameters in posterior sd "
                    "against the error level ([tolerance] section).")
    add_command_arguments(parser, plots=True, resume="default", out_default="tolerance")
    parser.add_argument("--force", action="store_true",
                        help="discard a checkpoint made with another configuration")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command; returns 0 on success."""
    cfg = config_from_args(args)  # configuration errors before the heavy imports
    from eorinfer.pipeline.preflight import check_memory

    check_memory(cfg, design=False, simulate=True, steps=("tolerance",))
    from eorinfer.pipeline.observed_data import check_lst_command

    check_lst_command(cfg, "eorinfer tolerance")  # K LST bins it can simulate, before any file
    from eorinfer.config import check_same_config, write_config_complete
    from eorinfer.pipeline.tolerance import run_tolerance
    from eorinfer.pipeline.tolerance_io import write_tolerance
    from eorinfer.utils.jsonable import jsonable

    outdir = Path(args.out) if args.out else default_outdir(cfg.name, "tolerance")
    claim(outdir, "tolerance")
    checkpoint = outdir / "tolerance_checkpoint.json"
    if args.force:
        checkpoint.unlink(missing_ok=True)
    else:
        check_same_config(cfg, outdir)
    files = [str(write_config_complete(cfg, outdir, {"command": "tolerance"}))]
    result = run_tolerance(cfg, checkpoint=checkpoint, progress=not (args.json or args.quiet))
    files += [str(p) for p in write_tolerance(result, outdir).values()]
    if not args.no_plots:
        from eorinfer.report.tolerance_plots import plot_tolerance

        title = (f"{result.meta['signal_model']} ({', '.join(result.meta['fit_params'])}), "
                 f"log-poly degree {result.meta['foreground_degree']}, "
                 f"{result.meta['n_kept']} antennas")
        files.append(str(plot_tolerance(result.rows, result.summary, outdir / "tolerance.png",
                                        threshold=cfg.tolerance.sd_threshold,
                                        dof=result.reference["dof"], title=title)))
    if args.json:
        print_json(jsonable({"summary": result.summary, "thresholds": result.thresholds,
                    "reference": {k: v for k, v in result.reference.items()
                                  if k not in ("sigma_k", "t_ref_k", "freq_mhz")},
                    "rows": result.rows, "meta": result.meta, "files": files}))
    else:
        log(f"tolerance: wrote {', '.join(files)}")
        for kind, level in result.thresholds.items():
            where = "never (within the levels tried)" if level is None else f"at rms {level:g}"
            log(f"  {kind}: median bias exceeds {cfg.tolerance.sd_threshold:g} sd {where}")
    return 0
