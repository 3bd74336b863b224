"""Bad-input rows of the CLI spellings removed in 0.2.0 (issue #22 item 3).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment): an old spelling is refused in one line naming what replaced it, before the
configuration is read or ``--out`` is made, so nothing is written. Every spelling is in
``tests/cli/test_cli_flags.py``; these rows add the "nothing written" check.
"""

from __future__ import annotations

from pathlib import Path


def _config(tmp: Path) -> None:
    (tmp / "c.toml").write_text('[beam]\nkind = "gaussian"\n[sky]\nnside = 8\n')


CASES = [
    ("removed-fit-sampler", ["fit", "{tmp}/c.toml", "--sampler", "dynesty", "--out", "{out}"],
     "--sampler dynesty was removed in 0.2.0; use --set sampler.name=dynesty", _config, {}),
    ("removed-run-data", ["run", "{tmp}/c.toml", "--data", "{tmp}/d.csv", "--out", "{out}"],
     "was removed in 0.2.0; use --set data.file=", _config, {}),
    ("removed-prune-grid", ["prune", "--grid", "7", "--out", "{out}"],
     "--grid 7 was removed in 0.2.0; use --set array.size=7", None, {}),
    ("removed-simulate-no-plot", ["simulate", "{tmp}/c.toml", "--no-plot", "--out", "{out}"],
     "--no-plot was removed in 0.2.0; use --no-plots", _config, {}),
    ("removed-sbc-n", ["sbc", "--n", "5", "--out", "{out}"],
     "--n 5 was removed in 0.2.0; use --set sbc.n=5", None, {}),
    ("removed-signal-plot", ["signal", "--plot", "{tmp}/s.png"],
     "--plot was removed in 0.2.0; use --out DIR", None, {}),
    ("removed-signal-set-parameter", ["signal", "--set", "J0=5", "--out", "{out}"],
     "--set J0=5 for a model parameter was removed in 0.2.0; use --param J0=5", None, {}),
]
