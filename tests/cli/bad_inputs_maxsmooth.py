"""Bad-input rows for the maximally smooth foreground (issue #25, item 4).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment). Its profile likelihood needs a fixed noise sd and at least N + 2 channels.
"""

from __future__ import annotations

from pathlib import Path

ROWS8 = "".join(f"{50 + 5 * i},{4 - i / 10:.1f},0.01\n" for i in range(8))


def _setup(noise: str, degree: int):
    def setup(tmp: Path) -> None:
        (tmp / "fit.toml").write_text(f'[noise]\nmodel = "{noise}"\n[signal]\nmodel = "none"\n'
                                      f'[foreground]\nmodel = "maxsmooth"\ndegree = {degree}\n')
        (tmp / "spec.txt").write_text(ROWS8)
    return setup


FIT = ["fit", "{tmp}/fit.toml", "--set", "data.file={tmp}/spec.txt", "--out", "{out}",
       "--no-plots"]

CASES = [
    ("maxsmooth-fitted-noise", FIT, "foreground.model = 'maxsmooth' is not allowed",
     _setup("fit", 2), {}),
    ("maxsmooth-degree-too-high", FIT, "foreground.degree = 7 is not allowed",
     _setup("given", 7), {}),
]

CASES += [
    # a profile likelihood has no evidence: compare refuses it before any work
    ("compare-maxsmooth", ["compare", "{tmp}/fit.toml", "--set", "data.file={tmp}/spec.txt",
                           "--out", "{out}"],
     "foreground.model = 'maxsmooth' is not allowed: expected a family with a marginal",
     _setup("given", 4), {}),
]
