"""``eorinfer prune [CONFIG] [--set array.size=S | --design design.nc] [--set prune.*] [--json]``.

Removes redundant baselines from a grid layout and prints (or, with ``--json``, emits one JSON
object with) the kept antennas ``[[p, q], ...]``. With ``--design`` (or the configuration's
``design.file``, which must be for its ``array``) the layout and weights come from a
``design.nc``: every strategy reports the worst-channel eta_max for those weights and
``budget`` minimises it. ``--out DIR`` writes ``prune.json``, ``config_complete.toml``,
``pruning.png`` and, with ``--design``, ``design_pruned.nc`` (kept antennas and eta_max
filled in).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.cli.common import (
    add_command_arguments,
    claim,
    config_from_args,
    log,
    print_json,
)
from eorinfer.errors import ConfigError, InputError

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.config.design import PruneConfig
    from eorinfer.design.pruned import PruneOutcome, PruneSpec
    from eorinfer.design.pruning import PruneResult
    from eorinfer.products.design import DesignProduct


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``prune`` sub-command."""
    from eorinfer.design.pruning import ORDERS, STRATEGIES

    parser = subparsers.add_parser(
        "prune", help="remove redundant baselines (fewest antennas, or a correlator budget)",
        description="Keep few antennas while every baseline vector of the full grid is still "
                    "measured (the correlation paradigm then equals the full DBF array). "
                    "Settings (--set KEY=VALUE): array.size (odd grid size s >= 3), "
                    f"prune.strategy ({', '.join(STRATEGIES)}; 'none' means 'search' here), "
                    f"prune.order ({', '.join(ORDERS)}), prune.budget (antennas kept by "
                    "'budget'), prune.seed, prune.search_attempts, prune.search_iterations.")
    add_command_arguments(parser, plots=True, out_default=None)
    parser.add_argument("--design", default=None, metavar="FILE",
                        help="design.nc: layout and weights (for eta_max and 'budget')")
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="stop the search after this wall time (result then depends on "
                             "the machine)")
    parser.set_defaults(func=run)


def _layout(args: argparse.Namespace, cfg: AnalysisConfig) -> tuple[Any, Any, Any, Any, int]:
    from eorinfer.design.baselines import check_grid_size, grid_indices

    size_default = cfg.array.size
    path = args.design if args.design is not None else cfg.design.file
    if path is not None:
        from eorinfer.pipeline.assemble_design import check_design_for
        from eorinfer.products.design import read_design

        product = read_design(path)  # a truncated or foreign file is an InputError
        if args.design is None:  # design.file of the configuration: it must be for its array
            check_design_for(product, cfg, path, cover=True)
        if product.p is None or product.q is None:
            raise InputError(f"design file {str(path)!r} has no grid indices p, q: pruning "
                             "needs a grid layout (arbitrary layouts have no redundant "
                             "baselines)")
        return product.p, product.q, product.weights, product, int(product.size)
    size = check_grid_size(size_default, "array.size")
    p, q = grid_indices(size)
    return p, q, None, None, size


def _spec(args: argparse.Namespace, pc: PruneConfig) -> PruneSpec:
    """The prune settings of ``[prune]`` and ``--time-limit``, each checked (ConfigError)."""
    from eorinfer.design.pruned import PruneSpec
    from eorinfer.design.pruning import ORDERS, STRATEGIES

    strategy = pc.strategy if pc.strategy != "none" else "search"
    if strategy not in STRATEGIES:
        raise ConfigError("prune.strategy", strategy, "one of " + ", ".join(STRATEGIES))
    if pc.order not in ORDERS:
        raise ConfigError("prune.order", pc.order, "one of " + ", ".join(ORDERS))
    if strategy == "budget" and pc.budget is None:
        raise ConfigError("prune.budget", None, "a number of antennas with prune.strategy = "
                          "'budget'")
    if pc.budget is not None and strategy != "budget":
        raise ConfigError("prune.budget", pc.budget, "only with prune.strategy = 'budget' "
                          "(or leave prune.budget out)")
    if pc.search_attempts < 0:
        raise ConfigError("prune.search_attempts", pc.search_attempts, "an integer >= 0")
    if pc.search_iterations < 1:
        raise ConfigError("prune.search_iterations", pc.search_iterations, "an integer >= 1")
    if args.time_limit is not None and not args.time_limit > 0:
        raise ConfigError("--time-limit", args.time_limit, "a number of seconds > 0")
    return PruneSpec(strategy, pc.order, pc.budget, pc.seed,
                     {"attempts": pc.search_attempts, "iterations": pc.search_iterations,
                      "time_limit_s": args.time_limit})


def _payload(spec: PruneSpec, res: PruneResult, size: int, has_weights: bool) -> dict[str, Any]:
    return {
        "grid": size, "n": res.n, "antennas": res.antennas(), "strategy": spec.strategy,
        "order": spec.order, "seed": spec.seed, "coverage_ok": res.coverage_ok,
        "n_baselines": res.n_baselines, "n_antennas_full": int(res.kept.size),
        "lower_bound": res.lower_bound,
        "eta_max_worst": None if np.isnan(res.eta_worst) else res.eta_worst,
        "weights": "design" if has_weights else
        ("uniform" if spec.strategy == "budget" else None),
        "info": {k: (float(v) if isinstance(v, float | np.floating) else v)
                 for k, v in res.info.items()},
    }


def _write(args: argparse.Namespace, cfg: AnalysisConfig, payload: dict[str, Any],
           spec: PruneSpec, outcome: PruneOutcome, product: DesignProduct | None,
           size: int) -> list[Path]:
    """``prune.json``, ``config_complete.toml``, ``design_pruned.nc`` and ``pruning.png``."""
    from eorinfer.config import config_to_dict, write_config_complete
    from eorinfer.utils.io import atomic_write_text
    from eorinfer.utils.provenance import config_hash, provenance

    out, res = Path(args.out), outcome.result
    record = dict(payload, kept=res.kept.astype(int).tolist(), p=res.p.tolist(),
                  q=res.q.tolist(), provenance=provenance())
    files = [atomic_write_text(out / "prune.json", json.dumps(record, indent=1)),
             write_config_complete(cfg, out, {"command": "prune"})]
    if product is not None:
        from eorinfer.pipeline.assemble_design import prune_design
        from eorinfer.products.design import write_design

        # eta_max and the exact noise of the new kept set (the sky, site, element and
        # receiver of this configuration)
        pruned = prune_design(cfg, product, spec, outcome=outcome).product
        payload["noise_factor_worst"] = float(np.max(pruned.noise_factor))
        payload["sky_efficiency_worst"] = float(np.min(pruned.sky_efficiency))
        payload["pattern_error_worst"] = pruned.settings["prune"]["pattern_error"]["worst"]
        files.append(write_design(pruned, out / "design_pruned.nc",
                                  config_hash(config_to_dict(cfg))))
    if not args.no_plots:
        from eorinfer.report.pruning_plots import save_pruning_figure

        files.append(save_pruning_figure(
            out / "pruning.png", res.p, res.q, res.kept,
            f"{size} x {size} grid, {outcome.strategy}: {res.n} antennas kept"))
    return files


def _report(payload: dict[str, Any], size: int) -> None:
    log(f"prune: {size} x {size} grid, strategy {payload['strategy']} (order "
        f"{payload['order']}): {payload['n']} of {payload['n_antennas_full']} antennas kept, "
        f"{payload['n_baselines']} baseline vectors (incl. zero), coverage "
        f"{'complete' if payload['coverage_ok'] else 'INCOMPLETE'}")
    if payload["eta_max_worst"] is not None:
        log(f"  worst-channel eta_max: {payload['eta_max_worst']:.4f} (Appendix)")
    if "noise_factor_worst" in payload:
        log(f"  worst-channel exact noise factor {payload['noise_factor_worst']:.4g}, "
            f"lowest sky efficiency {payload['sky_efficiency_worst']:.3g}")
        log(f"  pruning error from unequal element patterns: "
            f"{payload['pattern_error_worst']:.3g} rms relative beam difference (worst channel)")
    print(" ".join(f"({a},{b})" for a, b in payload["antennas"]))
    for f in payload.get("files", []):
        log(f"  wrote {f}")


def run(args: argparse.Namespace) -> int:
    """Run the command; returns 0 on success."""
    cfg = config_from_args(args)  # configuration errors before the heavy imports
    spec = _spec(args, cfg.prune)
    from eorinfer.design.pruned import kept_antennas

    p, q, weights, product, size = _layout(args, cfg)
    if args.out:
        claim(args.out, "prune")
    outcome = kept_antennas(p, q, spec, weights)
    payload = _payload(spec, outcome.result, size, weights is not None)
    if args.out:
        files = _write(args, cfg, payload, spec, outcome, product, size)
        payload["files"] = [str(f) for f in files]
    if args.json:
        print_json(payload)
    else:
        _report(payload, size)
    return 0
