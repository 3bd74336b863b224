"""The verdict section of the run report: convergence, sampler agreement and the referee.

Read from ``fit/verdicts.json`` (written by :mod:`eorinfer.pipeline.fit`) and put first in
the report by :func:`eorinfer.pipeline.report.build_run_report`, so that a posterior that
failed a check is said plainly before any of its figures.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from eorinfer.report.html import Code, Section, Table, Text


def imprecise_runs(ver: dict[str, Any]) -> list[str]:
    """The runs of a ``verdicts.json`` body, the referee included, that are IMPRECISE.

    Converged or not: each run's precision statement
    (:func:`eorinfer.results.convergence.precision_of`).
    """
    from eorinfer.results.convergence import precision_of

    runs = {n: e.get("convergence") or {} for n, e in ver.get("samplers", {}).items()}
    if ver.get("referee"):
        runs["referee"] = ver["referee"].get("convergence") or {}
    return [n for n, v in runs.items() if precision_of(v)]


def prior_warning_lines(run_dir: Path) -> list[str]:
    """Priors of the run's configuration that exclude the injected value.

    See :func:`eorinfer.pipeline.checks.prior_warnings`; none for a measured spectrum.
    """
    conf = run_dir / "config_complete.toml"
    if not conf.is_file():
        return []
    from eorinfer.config import read_config_complete
    from eorinfer.errors import EorinferError
    from eorinfer.pipeline.checks import prior_warnings

    try:
        cfg, _ = read_config_complete(conf)
    except EorinferError:
        return []
    return [] if cfg.data.file else prior_warnings(cfg)


def verdict_sections(run_dir: Path) -> list[Section]:
    """The report's first lines: every convergence and agreement verdict, said plainly.

    Parameters
    ----------
    run_dir : pathlib.Path
        The run folder (its ``fit/verdicts.json`` is read).

    Returns
    -------
    list of Section
        One section, or none when the run has no fit.
    """
    path = run_dir / "fit" / "verdicts.json"
    if not path.is_file():
        if (run_dir / "fit").is_dir():
            return [Section("Verdicts", (Text("NO VERDICTS: fit/verdicts.json is missing, so "
                                              "no posterior of this run has been checked."),))]
        return []
    ver = json.loads(path.read_text(encoding="utf-8"))
    head = ("Every posterior below passed its convergence check." if ver.get("converged")
            else "WARNING: at least one posterior below is NOT CONVERGED; do not publish its "
                 "figures.")
    imprecise = imprecise_runs(ver)
    if imprecise:
        head += (f" Note: {', '.join(imprecise)} {'is' if len(imprecise) == 1 else 'are'} "
                 "IMPRECISE for some parameters (an ESS from the MC errors below the "
                 "threshold; see the lines below, which state every run's precision, "
                 "converged or not): those figures carry large MC errors.")
    agree = ver.get("agreement")
    if agree and agree.get("verdict") == "fail":
        head += " WARNING: the samplers DISAGREE (see the agreement table)."
    blocks: list[Any] = [Text(head), Code("\n".join(ver.get("lines", [])))]
    blocks[1:1] = [Text("WARNING: " + w.removeprefix("warning: "))
                   for w in prior_warning_lines(run_dir)]
    if agree:
        rows = tuple((n, e["z_mean"], e["sd_ratio"], e["sd_ratio_tolerance"], e["z_q05"],
                      e["z_q95"], e["ecdf_pvalue"], "pass" if e["pass"] else
                      "FAIL: " + ", ".join(e["failed"]))
                     for n, e in agree["per_parameter"].items())
        blocks.append(Table(("parameter", "d mean [MC err]", "sd ratio", "+- tolerance",
                             "d q05 [MC err]", "d q95 [MC err]", "ECDF p (ESS-aware)",
                             "verdict"), rows, fmt="{:.3g}",
                            caption=f"{agree['samplers'][0]} against {agree['samplers'][1]}: "
                                    f"each statistic fails beyond {agree['z_crit']:.2f} MC "
                                    f"errors (family-wise alpha {agree['alpha']})"))
    ref = ver.get("referee")
    if ref:
        rows = []
        for name, e in ref["samplers"].items():
            for p, tm in e["tail_masses"].items():
                rows.append((name, p, tm["below_ref_q05"], tm["above_ref_q95"],
                             e["agreement"]["per_parameter"][p]["sd_ratio"],
                             "pass" if e["agreement"]["per_parameter"][p]["pass"] else "FAIL"))
        flag = " (> 0.7: UNRELIABLE)" if ref["pareto_k"] > 0.7 else ""
        blocks.append(Text(f"Referee (independent importance sampling, PSIS): ln Z = "
                           f"{ref['logz']:.2f} +- {ref['logzerr']:.2f}, Pareto k = "
                           f"{ref['pareto_k']:.2f}{flag}, "
                           f"Kish ESS {ref['kish_ess']:.0f}, {ref['n_calls']} likelihood calls "
                           f"in {ref['wall_s']:.1f} s."))
        blocks.append(Table(("sampler", "parameter", "mass below referee q05",
                             "mass above referee q95", "sd / referee sd", "agrees"),
                            tuple(rows), fmt="{:.3g}",
                            caption="a sampler that matches the referee has 0.05 in each tail"))
    return [Section("Verdicts: convergence and sampler agreement", tuple(blocks))]
