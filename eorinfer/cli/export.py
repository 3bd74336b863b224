"""``eorinfer export RUN --to getdist|anesthetic|bilby|csv [--result NAME] [--out DIR]``.

Writes a fit's results in the formats other tools read (:mod:`eorinfer.results.export`):
getdist chains, a PolyChord-style dead-birth file for anesthetic, a bilby result JSON or a
plain CSV with weights. RUN is a fit folder (``chains/<name>/fit``), a run folder
(``chains/<name>``, read through ``fit/``) or one ``<sampler>.nc``; ``--out`` defaults to the
``export/`` sub-folder of the folder holding the results.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eorinfer.cli.common import add_command_arguments, claim, log, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` sub-command."""
    parser = subparsers.add_parser(
        "export", help="write a fit's results for getdist, anesthetic, bilby or as CSV",
        description="Export the results of a fit: --to getdist (root.txt, root.paramnames, "
                    "root.ranges), anesthetic (root_dead-birth.txt, root.paramnames; nested "
                    "runs), bilby (root_result.json) or csv (root.csv); root is the sampler "
                    "name. Writes only these files, into --out (default <fit folder>/export/).")
    parser.add_argument("run", metavar="RUN",
                        help="fit folder (chains/<name>/fit), run folder or <sampler>.nc")
    parser.add_argument("--to", required=True, metavar="FORMAT",
                        help="getdist, anesthetic, bilby or csv")
    parser.add_argument("--result", action="append", default=None, metavar="NAME",
                        help="export only this result (dynesty, emcee, referee; repeatable)")
    add_command_arguments(parser, config=None, out_default="fit/export")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Export the results; print the files written."""
    from eorinfer.results.export import check_format, export_run, find_results

    check_format(args.to)
    found = find_results(args.run)
    outdir = Path(args.out) if args.out else next(iter(found.values())).parent / "export"
    claim(outdir, "export")
    files = export_run(args.run, args.to, outdir, args.result)
    if args.json:
        print_json({"outdir": str(outdir), "format": args.to, "files": [str(f) for f in files]})
    elif not args.quiet:
        for f in files:
            log(f"wrote {f}")
    return 0
