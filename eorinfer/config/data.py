"""Configuration section of a measured spectrum: ``[data]``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from eorinfer.config.core import setting
from eorinfer.errors import ConfigError


@dataclass(frozen=True)
class DataConfig:
    """A measured sky spectrum to fit instead of mock data (see docs/measured.md).

    With ``file`` set, ``eorinfer fit``, ``run``, ``compare`` and the report work on this
    spectrum: nothing is simulated or injected, and the frequency grid is that of the data.
    """

    file: str | None = setting(None, doc="spectrum file: CSV / TSV / whitespace text (with or "
                               "without a header) or netCDF; unset: mock data")
    columns: dict[str, str | int] = setting(
        default_factory=dict, doc="role (freq, t, sigma, weight) -> column name or 0-based "
        "position (unset roles are found by name, or by position without a header)")
    band_mhz: tuple[float, ...] | None = setting(None, doc="[min, max]: keep only channels "
                                                 "inside (inclusive)", unit="MHz", gt=0)
    flag_mhz: tuple[tuple[float, ...], ...] = setting(
        (), doc="extra [min, max] ranges to flag (inclusive)", unit="MHz")
    freqs: Literal["ignore", "error"] = setting(
        "ignore", doc="a [freqs] grid that disagrees with the data: 'ignore' (the data grid "
        "is used, with a message) or 'error'")

    def check(self, prefix: str) -> None:
        """band_mhz and every flag range are [min, max] with min < max."""
        ranges = [("band_mhz", self.band_mhz)] if self.band_mhz is not None else []
        ranges += [(f"flag_mhz[{i}]", r) for i, r in enumerate(self.flag_mhz)]
        for key, r in ranges:
            if len(r) != 2 or not r[0] < r[1]:
                raise ConfigError(f"{prefix}.{key}", list(r), "[min, max] in MHz with min < max")
