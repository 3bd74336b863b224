"""Bad-input rows for the embedded element patterns (issue #26 item 1, review item 6e).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment). An embedded element inside an array (the weight design's element, a station
beam's element) has its k x k neighbourhoods cut from ``beam.embedded_grid_size`` x
``beam.embedded_grid_size`` antennas at ``beam.embedded_spacing_m``: that grid must be the
array's, else every antenna's neighbours sit at the wrong places. Refused before any NEC run.
"""

from __future__ import annotations

SMALL = ["--set", "sky.nside=8", "--set", "freqs.step_mhz=10.0", "--set", "design.nside=8",
         "--set", "array.size=5"]
EMB = ["--set", "beam.element=embedded"]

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
]
