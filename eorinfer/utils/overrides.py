"""``--set KEY=VALUE`` overrides: the key path and the TOML value of one override.

Kept apart from :mod:`eorinfer.config` so that a light command (``eorinfer signal``) reads its
overrides without loading every configuration section.
"""

from __future__ import annotations

import tomllib
from typing import Any

from eorinfer.errors import ConfigError


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse one ``--set section.key=value`` override.

    The value is read as a TOML value (numbers, booleans, strings in quotes, arrays,
    inline tables); anything that is not valid TOML is taken as a bare string, so
    ``--set sky.map=../shared/data/haslam408_nside64.fits`` works without quotes.

    Parameters
    ----------
    text : str
        ``"a.b.c=value"``.

    Returns
    -------
    (list of str, object)
        The key path and the value.
    """
    if "=" not in text:
        raise ConfigError("--set", text, "KEY=VALUE, e.g. sky.spectral_index=-2.6")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError("--set", text, "a dotted key such as beam.theta_b_deg")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.split("."), value
