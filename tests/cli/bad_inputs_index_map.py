"""Bad-input rows for ``sky.index_map`` (issue #25 item 2).

Collected by ``tests/cli/test_bad_inputs.py`` (same row shape: id, argv, message fragment,
set-up, environment). A value that is neither a construction name nor an existing file is one
line naming ``sky.index_map`` and the constructions.
"""

from __future__ import annotations

SIM = ["simulate", "--set", "beam.kind=gaussian", "--set", "sky.nside=8", "--set",
       "freqs.step_mhz=10.0", "--out", "{out}"]

CASES = [
    ("sky-index-map-unknown-name", SIM + ["--set", "sky.index_map=brightness_latitud"],
     "sky.index_map = 'brightness_latitud' is not allowed: expected a construction name "
     "(brightness_latitude) or an existing HEALPix FITS file", None, {}),
    ("sky-index-map-missing-file", SIM + ["--set", "sky.index_map={tmp}/none.fits"],
     "or an existing HEALPix FITS file", None, {}),
]
