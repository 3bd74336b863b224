"""``eorinfer simulate [CONFIG] [--out DIR] [--set k=v ...] [--json]``.

Writes ``spectrum.nc`` (T in K against frequency in MHz, plus an LST axis when
``observation.lst_bins > 0``), ``spectrum.png`` (spectrum and degree-3/7 log-polynomial
residuals), ``config_complete.toml`` and, with ``--beam-profiles``, ``beam_profiles.png``
into ``--out`` (default ``chains/<name>/simulate``).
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
    """Add the ``simulate`` sub-command."""
    parser = subparsers.add_parser(
        "simulate", help="simulate a drift-scan spectrum (sky x beam at a site)",
        description="Simulate the 24 h average (and optionally LST-resolved) antenna "
                    "temperature of a zenith drift scan. Without a sky map the built-in "
                    "analytic sky (an approximation) is used.")
    add_command_arguments(parser, plots=True, out_default="simulate")
    parser.add_argument("--force", action="store_true",
                        help="overwrite a simulation of another configuration in --out")
    parser.add_argument("--beam-profiles", action="store_true",
                        help="also write beam_profiles.png (E- and H-plane cuts in dB at the "
                             "first, middle and last channel)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command; returns 0 on success."""
    cfg = config_from_args(args)  # configuration errors before the heavy imports
    from eorinfer.pipeline.preflight import check_memory

    check_memory(cfg, design=False, simulate=True)  # sizes and design.file, before them too
    from eorinfer.config import check_same_config, config_to_dict, write_config_complete
    from eorinfer.foreground.chromaticity import residual_rms
    from eorinfer.pipeline.assemble_simulate import simulate
    from eorinfer.products.spectrum import write_spectrum

    outdir = Path(args.out) if args.out else default_outdir(cfg.name, "simulate")
    claim(outdir, "simulate")  # before computing: writable, not another command's, locked
    if not args.force:
        check_same_config(cfg, outdir)
    spec = simulate(cfg, progress=not (args.json or args.quiet))
    fig = beam_fig = None
    from eorinfer.report.simulate_plots import save_figure

    if args.beam_profiles:
        from eorinfer.pipeline.assemble_design import make_beam
        from eorinfer.report.simulate_plots import plot_beam_profiles

        freq = spec.freq_mhz
        picks = sorted({float(freq[0]), float(freq[freq.size // 2]), float(freq[-1])})
        beam_fig = plot_beam_profiles(make_beam(cfg), picks)
    if not args.no_plots:  # build everything before writing anything
        from eorinfer.report.simulate_plots import plot_spectrum

        title = (f"sky: {spec.sky_label}\nbeam: {spec.beam_label}; "
                 f"latitude {spec.latitude_deg:g} deg")
        fig = plot_spectrum(spec.freq_mhz, spec.t_ant_k, title=title, t_lst_k=spec.t_lst_k,
                            lst_hours=spec.lst_hours)
    files = [str(write_spectrum(spec, outdir / "spectrum.nc", config_to_dict(cfg)))]
    if fig is not None:
        files.append(str(save_figure(fig, outdir / "spectrum.png")))
    if beam_fig is not None:
        files.append(str(save_figure(beam_fig, outdir / "beam_profiles.png")))
    files.append(str(write_config_complete(cfg, outdir, {"command": "simulate"})))
    residual = {str(d): v for d, v in residual_rms(spec.freq_mhz, spec.t_ant_k).items()}
    if args.json:
        payload = {"freq_mhz": spec.freq_mhz, "t_ant_k": spec.t_ant_k,
                   "sky": spec.sky_label, "beam": spec.beam_label,
                   "sky_is_approximation": spec.is_approximation,
                   "latitude_deg": spec.latitude_deg, "residual_rms_k": residual,
                   "files": files}
        if spec.t_lst_k is not None:
            payload["lst_hours"] = spec.lst_hours
            payload["t_lst_k"] = spec.t_lst_k
        print_json(payload)
    else:
        note = " (APPROXIMATE analytic sky)" if spec.is_approximation else ""
        log(f"simulate: wrote {', '.join(files)}{note}")
        for deg, rms in residual.items():
            log(f"  degree-{deg} log-poly residual rms: {rms * 1e3:.4g} mK")
    return 0
