"""``eorinfer sky download [--url URL] [--sha256 HEX] [--cache DIR] [--force] [--json]``.

Fetches a HEALPix sky map (default: the Remazeilles et al. 2015 Haslam 408 MHz map from
LAMBDA) into the user cache; use the printed path as ``sky.map``.
"""

from __future__ import annotations

import argparse

from eorinfer.cli.common import add_command_arguments, log, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sky`` sub-command (with its ``download`` action)."""
    from eorinfer.sky.download import REMAZEILLES_URL

    parser = subparsers.add_parser("sky", help="sky maps: download into the cache")
    actions = parser.add_subparsers(dest="sky_command", metavar="ACTION")
    dl = actions.add_parser("download", help="download a sky map into the user cache",
                            description="Download a HEALPix sky map into the cache "
                                        "($EORINFER_CACHE, $XDG_CACHE_HOME/eorinfer or "
                                        "~/.cache/eorinfer), verifying its SHA-256.")
    dl.add_argument("--url", default=REMAZEILLES_URL, help=f"source (default {REMAZEILLES_URL})")
    dl.add_argument("--sha256", default=None, metavar="HEX",
                    help="expected SHA-256; a mismatch leaves nothing in the cache")
    dl.add_argument("--cache", default=None, metavar="DIR", help="cache folder")
    dl.add_argument("--force", action="store_true", help="download even if cached")
    dl.add_argument("--allow-file-url", action="store_true",
                    help="accept a local file:// URL (copied into the cache after the same "
                         "HEALPix check)")
    add_command_arguments(dl, config=None, out=False)  # --cache is where it writes
    parser.set_defaults(func=run, _parser=parser)


def run(args: argparse.Namespace) -> int:
    """Run ``eorinfer sky <action>``; returns 0 on success."""
    if getattr(args, "sky_command", None) != "download":
        args._parser.print_help()
        return 2
    from eorinfer.sky.download import download_map, sha256_file

    path, cached = download_map(args.url, sha256=args.sha256, cache_dir=args.cache,
                                force=args.force, allow_file=args.allow_file_url)
    digest = sha256_file(path)
    if args.json:
        print_json({"path": str(path), "sha256": digest, "from_cache": cached,
                    "verified": args.sha256 is not None})
    else:
        state = "already in the cache" if cached else "downloaded"
        check = "verified" if args.sha256 else "NOT verified (no --sha256 given)"
        log(f"sky download: {state}: {path}\n  sha256 {digest} ({check})\n"
            f"  use it with: --set sky.map={path}")
    return 0
