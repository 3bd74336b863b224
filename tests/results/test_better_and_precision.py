"""The better-run rule (issue 23, item 3) and the precision beside every verdict (item 4)."""

import json
from dataclasses import replace

import numpy as np

from eorinfer.products.result import Result
from eorinfer.results.agreement import agreement, better_of, ess_ratio
from eorinfer.results.convergence import (
    mcmc_verdict,
    nested_verdict,
    one_line,
    precision_of,
    with_precision,
)

NAMES = ("T0", "dzT")


def _emcee(rng, ess_bulk=207.0, ess_tail=230.0, converged_tau=True):
    """An unweighted run whose verdict fails only on ESS (207 in every parameter)."""
    x = rng.standard_normal((4000, 2))
    per = {n: {"rhat": 1.004, "ess_bulk": ess_bulk, "ess_tail": ess_tail, "tau": 20.0,
               "ess_bulk_mc": ess_bulk, "ess_tail_mc": ess_tail} for n in NAMES}
    hist = [[20.0, 20.0], [20.0, 20.0]] if converged_tau else [[10.0, 10.0], [20.0, 20.0]]
    v = mcmc_verdict(per, 2000, 2, hist)
    return Result(samples=x, weights=np.full(4000, 1 / 4000), log_likelihood=np.zeros(4000),
                  log_prior=np.zeros(4000), param_names=NAMES, sampler="emcee",
                  meta={"convergence": v})


def _collapsed_dynesty(rng):
    """The recorded case: a nested run whose weight sits on 5 draws (Kish ESS 5) and whose
    replicate errors are small, so that each parameter's error-equivalent ESS is large."""
    x = rng.standard_normal((2000, 2)) * 0.3 + 0.2
    w = np.full(2000, 1e-9)
    w[:5] = 1.0
    w /= w.sum()
    tiny = {"mean": 1e-4, "sd": 1e-4, "q05": 1e-4, "q95": 1e-4}
    mcse = {n: dict(tiny) for n in NAMES}
    v = nested_verdict(w, NAMES, stopped_by="dlogz", dlogz_final=0.01, dlogz_target=0.5,
                       samples=x, mcse=mcse)
    return Result(samples=x, weights=w, log_likelihood=np.zeros(2000),
                  log_prior=np.zeros(2000), param_names=NAMES, sampler="dynesty",
                  meta={"convergence": v, "mcse": mcse})


def test_a_collapsed_nested_run_is_never_named_better_than_an_ess_207_chain():
    rng = np.random.default_rng(23)
    em, dy = _emcee(rng), _collapsed_dynesty(rng)
    vd, ve = dy.meta["convergence"], em.meta["convergence"]
    # the recorded case: both unconverged, dynesty failing one criterion (Kish ESS 5) with a
    # large error-equivalent ESS per parameter, emcee failing one ESS criterion per parameter
    assert not vd["converged"] and not ve["converged"]
    assert round(dy.ess()) == 5 and len(vd["reasons"]) == 1
    assert min(vd["per_parameter"]["T0"]["ess_bulk"], vd["per_parameter"]["T0"]["ess_tail"]) > 1000
    assert len(ve["reasons"]) == 2
    # the earlier rule (fewer failed criteria first) named dynesty
    assert len(vd["reasons"]) < len(ve["reasons"])
    assert abs(ess_ratio(dy)[1] - 5.0) < 0.01
    assert ess_ratio(em)[:2] == (207.0 / 400.0, 207.0)
    for order in ((em, dy), (dy, em)):
        best, why = better_of(order)
        assert best == "emcee", why
        assert "neither converged" in why and "207" in why
    # the agreement fails (dynesty's 5 draws claim tiny errors): emcee is named the better
    # run, so sampler.remedy = "rerun" reruns dynesty (pipeline.fit._rerun_worse reruns the
    # sampler that is not ``better``)
    agree = agreement([em, dy])
    assert agree["verdict"] == "fail" and agree["better"] == "emcee"


def test_converged_first_then_the_worst_parameter_ess_ratio_monotone():
    rng = np.random.default_rng(5)
    low_but_converged = _emcee(rng, ess_bulk=450.0, ess_tail=420.0)
    assert low_but_converged.meta["convergence"]["converged"]
    unconverged_big = _emcee(rng, ess_bulk=5000.0, ess_tail=5000.0, converged_tau=False)
    assert not unconverged_big.meta["convergence"]["converged"]
    unconverged_big = replace(unconverged_big, sampler="dynesty")
    assert better_of([unconverged_big, low_but_converged])[0] == "emcee"
    # monotone: between two unconverged runs, raising one's worst ESS makes it the better
    a = _emcee(rng, ess_bulk=100.0, ess_tail=300.0)
    for ess, winner in ((90.0, "emcee"), (110.0, "dynesty")):
        b = _emcee(rng, ess_bulk=ess, ess_tail=300.0)
        b = replace(b, sampler="dynesty")
        assert better_of([a, b])[0] == winner, ess


def test_precision_is_stated_beside_an_unconverged_verdict_too():
    rng = np.random.default_rng(7)
    em = _emcee(rng)  # unconverged: ESS 207 < 400 in both parameters
    line = one_line("emcee", em.meta["convergence"])
    assert line.startswith("emcee: NOT CONVERGED: ESS(T0) = 207")
    assert "; IMPRECISE: ESS(T0) = 207 from its MC errors" in line and "ESS(dzT) = 207" in line
    ok = _emcee(rng, ess_bulk=900.0, ess_tail=800.0)
    assert one_line("emcee", ok.meta["convergence"]) == (
        "emcee: converged; precise: every ESS from the MC errors >= 400 (smallest 800, T0)")
    # a collapsed nested run: NOT CONVERGED on Kish ESS, its per-parameter precision stated
    dy = _collapsed_dynesty(rng)
    assert "; precise: every ESS" in one_line("dynesty", dy.meta["convergence"])


def test_a_referee_style_verdict_gets_its_precision_from_its_sizes():
    """The referee stores no ``precision``: it is derived from the error-equivalent sizes."""
    v = {"converged": False, "reasons": ["Pareto k = 0.90 > 0.7: importance weights unreliable"],
         "criteria": {"pareto_k_max": 0.7, "ess_min": 400.0},
         "per_parameter": {"T0": {"ess_bulk": 120.0, "ess_tail": 95.0},
                           "dzT": {"ess_bulk": 2000.0, "ess_tail": 1500.0}}}
    assert precision_of(v) == ["ESS(T0) = 95 from its MC errors < 400"]
    w = with_precision(v)
    assert w["precise"] is False and w["precision"] == precision_of(v) and "precision" not in v
    assert one_line("referee", v) == ("referee: NOT CONVERGED: Pareto k = 0.90 > 0.7: importance "
                                      "weights unreliable; IMPRECISE: ESS(T0) = 95 from its MC "
                                      "errors < 400")
    v["per_parameter"]["T0"].update(ess_bulk=500.0, ess_tail=450.0)
    assert with_precision(v)["precise"] is True


def test_verdicts_json_carries_the_precision_of_every_run(tmp_path):
    from eorinfer.pipeline.fit import write_verdicts
    from eorinfer.pipeline.report_verdicts import imprecise_runs, verdict_sections

    rng = np.random.default_rng(9)
    em, ok = _emcee(rng), _emcee(rng, ess_bulk=900.0, ess_tail=800.0)
    ok = replace(ok, sampler="dynesty")
    (tmp_path / "fit").mkdir()
    write_verdicts({"emcee": em, "dynesty": ok}, None, None, tmp_path / "fit")
    ver = json.loads((tmp_path / "fit" / "verdicts.json").read_text())
    e, d = ver["samplers"]["emcee"]["convergence"], ver["samplers"]["dynesty"]["convergence"]
    assert e["precise"] is False and len(e["precision"]) == 2 and d["precise"] is True
    assert ver["lines"][0].startswith("emcee: NOT CONVERGED") and "IMPRECISE" in ver["lines"][0]
    assert "precise: every ESS" in ver["lines"][1]
    assert imprecise_runs(ver) == ["emcee"]
    head = verdict_sections(tmp_path)[0].blocks[0].text
    assert "emcee is IMPRECISE" in head and "converged or not" in head
