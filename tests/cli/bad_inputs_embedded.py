"""Bad-input rows for the embedded element patterns (issue #26 item 1, review items 6e, 1d).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment). An embedded element inside an array (the weight design's element, a station
beam's element) has its k x k neighbourhoods cut from ``beam.embedded_grid_size`` x
``beam.embedded_grid_size`` antennas at ``beam.embedded_spacing_m``: that grid must be the
array's, else every antenna's neighbours sit at the wrong places. A per-channel load table
must cover the band and have a positive resistance. All refused before any NEC run.
"""

from __future__ import annotations

from pathlib import Path

SMALL = ["--set", "sky.nside=8", "--set", "freqs.step_mhz=10.0", "--set", "design.nside=8",
         "--set", "array.size=5"]
EMB = ["--set", "beam.element=embedded"]
EMB_ALONE = ["--set", "beam.kind=embedded", "--set", "beam.embedded_load_file={tmp}/lna.txt"]


def _narrow_table(tmp: Path) -> None:
    (tmp / "lna.txt").write_text("80 40 10\n100 60 30\n")


def _bad_table(tmp: Path) -> None:
    (tmp / "lna.txt").write_text("50 40 10\n110 0 30\n")


CASES = [
    ("embedded-grid-size-not-the-array", ["design", "--out", "{out}", *SMALL, *EMB],
     "beam.embedded_grid_size = 13 is not allowed: expected array.size = 5", None, {}),
    ("embedded-spacing-not-the-array",
     ["design", "--out", "{out}", *SMALL, *EMB, "--set", "beam.embedded_grid_size=5",
      "--set", "beam.embedded_spacing_m=1.6"],
     "beam.embedded_spacing_m = 1.6 is not allowed: expected array.spacing_m = 1.5 m", None,
     {}),
    ("embedded-station-beam-grid-size",
     ["simulate", "--out", "{out}", *SMALL, *EMB, "--set", "beam.kind=station"],
     "beam.embedded_grid_size = 13 is not allowed: expected array.size = 5", None, {}),
    ("embedded-not-a-grid-layout",
     ["design", "--out", "{out}", *SMALL, *EMB, "--set", "beam.embedded_grid_size=5",
      "--set", "array.layout=line"],
     "array.layout = 'line' is not allowed: expected 'grid' or 'grid_free'", None, {}),
    ("embedded-load-table-missing", ["simulate", "--out", "{out}", *SMALL, *EMB_ALONE],
     "lna.txt' does not exist", None, {}),
    ("embedded-load-table-narrower-than-the-band",
     ["simulate", "--out", "{out}", *SMALL, *EMB_ALONE],
     "expected channels within the load table's 80-100 MHz", _narrow_table, {}),
    ("embedded-load-table-zero-resistance",
     ["simulate", "--out", "{out}", *SMALL, *EMB_ALONE],
     "beam.embedded_load_file = 'the load at 110 MHz' is not allowed", _bad_table, {}),
]
