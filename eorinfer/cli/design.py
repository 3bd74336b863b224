"""``eorinfer design [CONFIG] [--out DIR] [--set k=v ...] [--json] [--no-plots] [--no-check]``.

Writes ``design.nc`` (weights, layout, kept antennas, eta_max, per-channel beam metrics,
optimiser settings and timings), ``config_complete.toml`` and, unless ``--no-plots``, the four
figures (``weights.png``, ``beam_profiles.png``, ``eta_max.png``, ``layout.png``) into
``--out`` (default ``chains/<name>/design``). A killed run resumes from the checkpoint in the
same folder. Unless ``--no-check``, the 24 h spectrum through the designed beam and through
the element alone is simulated and the degree-3/7 log-polynomial residuals are printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from eorinfer.cli.common import (
    add_command_arguments,
    add_verbose_argument,
    claim,
    config_from_args,
    log,
    print_json,
)
from eorinfer.utils.outdir import default_outdir

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``design`` sub-command."""
    parser = subparsers.add_parser(
        "design", help="optimise the antenna weights of every channel (writes design.nc)",
        description="Design frequency-independent station beams: antenna weights per channel "
                    "(Eq. fobj) by the fast deterministic optimiser, PSO or the IDFT guess.")
    add_command_arguments(parser, plots=True, resume="default", out_default="design")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the 24 h spectrum residual check (array vs element)")
    parser.add_argument("--force", action="store_true",
                        help="start over in an --out folder made with another configuration")
    add_verbose_argument(parser)
    parser.set_defaults(func=run)


def _summary(product: object, cfg: AnalysisConfig) -> dict:
    from eorinfer.design.exact_noise import sensitivity_summary

    f = product.freq_mhz
    dev = np.asarray(product.max_dev_db)
    good = dev <= -40.0
    # highest channel up to which every channel (from the lowest) stays within -40 dB
    n_ok = int(np.argmin(good)) if not np.all(good) else good.size
    ok = f[:n_ok]
    return {"n_channels": int(f.size), "n_antennas": int(product.n_antennas),
            "n_kept": int(np.sum(product.kept)),
            "objective_max": float(np.nanmax(product.objective)),
            "max_dev_db_worst": float(np.nanmax(dev)),
            "highest_freq_within_minus40db_mhz": float(ok.max()) if ok.size else None,
            "all_channels_within_minus40db": bool(np.all(dev <= -40.0)),
            "eta_max_max": float(np.nanmax(product.eta_max))
            if np.any(np.isfinite(product.eta_max)) else None,
            "total_s": float(product.timings.get("total_s", np.nan)),
            "sensitivity": sensitivity_summary(product, cfg.design.min_sky_efficiency,
                                               cfg.design.max_weight_change)}


def run(args: argparse.Namespace) -> int:
    """Run the command; returns 0 on success."""
    cfg = config_from_args(args)  # configuration errors before the heavy imports
    from eorinfer.pipeline.preflight import check_memory

    check_memory(cfg, design=True, simulate=not args.no_check)  # sizes, before the imports too
    from eorinfer.config import check_same_config, write_config_complete
    from eorinfer.design.run import CHECKPOINT
    from eorinfer.pipeline.assemble_design import chromaticity_check, element_beam, run_design
    from eorinfer.products.design import write_design
    from eorinfer.utils.mpi import mpi_rank
    from eorinfer.utils.provenance import config_hash

    outdir = Path(args.out) if args.out else default_outdir(cfg.name, "design")
    claim(outdir, "design")
    if args.force:
        for name in (CHECKPOINT, CHECKPOINT + ".joint.npy", "config_complete.toml"):
            (outdir / name).unlink(missing_ok=True)
    check_same_config(cfg, outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    element = element_beam(cfg)
    product = run_design(cfg, progress=args.verbose and not (args.json or args.quiet),
                         outdir=outdir, element=element)
    if mpi_rank() != 0:
        return 0
    from eorinfer.config import config_to_dict

    files = [str(write_design(product, outdir / "design.nc", config_hash(config_to_dict(cfg))))]
    files.append(str(write_config_complete(cfg, outdir, {"command": "design"})))
    if not args.no_plots:
        from eorinfer.report.design_plots import write_design_figures

        files += [str(p) for p in write_design_figures(product, outdir, element=element)]
    summary = _summary(product, cfg)
    if not args.no_check:
        summary["residual_rms_k"] = chromaticity_check(cfg, product, element)
    if args.json:
        print_json({"summary": summary, "freq_mhz": product.freq_mhz,
                    "objective": product.objective, "max_dev_db": product.max_dev_db,
                    "eta_max": product.eta_max, "sky_efficiency": product.sky_efficiency,
                    "noise_factor": product.noise_factor,
                    "noise_factor_dbf": product.noise_factor_dbf,
                    "weight_change": product.weight_change, "optimizer": product.optimizer,
                    "timings": product.timings, "files": files})
    else:
        log(f"design: wrote {', '.join(files)}")
        log(f"  {summary['n_channels']} channels, {summary['n_antennas']} antennas "
            f"({summary['n_kept']} kept), optimiser {product.optimizer}, "
            f"{summary['total_s']:.1f} s")
        log(f"  worst deviation outside the main lobe: {summary['max_dev_db_worst']:.1f} dB; "
            f"highest channel within -40 dB: {summary['highest_freq_within_minus40db_mhz']}")
        sens = summary["sensitivity"]
        if "worst_channel_mhz" in sens:
            log(f"  sensitivity, worst channel {sens['worst_channel_mhz']:g} MHz: sky "
                f"efficiency {sens['sky_efficiency_min']:.3g}, exact noise factor "
                f"{sens['noise_factor_at_worst']:.3g} (Appendix eta_max "
                f"{sens['eta_max_at_worst']:.3g}); largest exact noise factor "
                f"{sens['noise_factor_max']:.3g} at {sens['noise_factor_max_mhz']:g} MHz")
        if "weight_change_max" in sens:
            log(f"  largest channel-to-channel weight change {sens['weight_change_max']:.3g} "
                f"at {sens['weight_change_max_mhz']:g} MHz (bound "
                f"{sens['max_weight_change']:g})")
        for text in sens["warnings"]:
            log(f"WARNING: {text}")
        res = summary.get("residual_rms_k")
        if res:
            for deg in res["array"]:
                log(f"  degree-{deg} residual rms of the 24 h spectrum: array "
                    f"{res['array'][deg] * 1e3:.4g} mK, element alone "
                    f"{res['element'][deg] * 1e3:.4g} mK")
    return 0
