"""Bad-input rows of ``eorinfer export`` (issue #24, item 3).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment): a RUN folder that does not exist, an unknown ``--to``, a folder with no result,
anesthetic asked for an MCMC result and a ``--result`` the folder does not hold. Each is
refused with one line, nothing written.
"""

from __future__ import annotations

from pathlib import Path


def _emcee_result(tmp: Path) -> None:
    import numpy as np

    from eorinfer.products.result import Result
    from eorinfer.products.result_io import write_result

    x = np.random.default_rng(0).standard_normal((40, 2))
    res = Result(samples=x, weights=np.full(40, 1 / 40), log_likelihood=np.zeros(40),
                 log_prior=np.zeros(40), param_names=("a0", "a1"), sampler="emcee", n_chains=4)
    (tmp / "fit").mkdir()
    write_result(res, tmp / "fit" / "emcee.nc")


CASES = [
    ("export-missing-run", ["export", "{tmp}/nope", "--to", "csv", "--out", "{out}"],
     "does not exist", None, {}),
    ("export-unknown-format", ["export", "{tmp}/fit", "--to", "fits", "--out", "{out}"],
     "--to", _emcee_result, {}),
    ("export-no-result", ["export", "{tmp}", "--to", "csv", "--out", "{out}"],
     "holds no result", lambda tmp: (tmp / "empty").mkdir(), {}),
    ("export-anesthetic-of-mcmc", ["export", "{tmp}/fit", "--to", "anesthetic", "--out",
                                   "{out}"], "nested-sampling run", _emcee_result, {}),
    ("export-unknown-sampler", ["export", "{tmp}/fit", "--to", "csv", "--result", "dynesty",
                                "--out", "{out}"], "--result", _emcee_result, {}),
]
