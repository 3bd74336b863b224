"""Configuration sections of the instrument simulator: frequencies, sky, site, beam, observation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from eorinfer.config.core import require_power_of_two, setting
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import beams


@dataclass(frozen=True)
class FreqsConfig:
    """Frequency channels: ``start_mhz`` to ``stop_mhz`` inclusive in steps of ``step_mhz``."""

    start_mhz: float = setting(50.0, doc="first channel centre", unit="MHz", gt=0)
    stop_mhz: float = setting(110.0, doc="last channel centre (inclusive)", unit="MHz", gt=0)
    step_mhz: float = setting(1.0, doc="channel spacing (also the channel width)", unit="MHz",
                              gt=0)

    def check(self, prefix: str) -> None:
        """Cross-field check: stop >= start."""
        if self.stop_mhz < self.start_mhz:
            raise ConfigError(f"{prefix}.stop_mhz", self.stop_mhz,
                              f"a value >= {prefix}.start_mhz = {self.start_mhz} MHz")

    def grid(self) -> np.ndarray:
        """Channel centres in MHz, shape (n_freq,)."""
        n = int(np.floor((self.stop_mhz - self.start_mhz) / self.step_mhz + 1e-9)) + 1
        return self.start_mhz + self.step_mhz * np.arange(n, dtype=float)


@dataclass(frozen=True)
class SkyConfig:
    """Sky brightness model.

    With ``map`` unset the built-in analytic Galactic synchrotron sky is used (an
    approximation, labelled as such in every output).
    """

    map: str | None = setting(None, doc="HEALPix FITS map at ref_freq_mhz (K); unset: analytic")
    ref_freq_mhz: float = setting(408.0, doc="frequency of the map", unit="MHz", gt=0)
    spectral_index: float = setting(-2.7, doc="uniform power-law index alpha of T ~ nu^alpha")
    index_map: str | None = setting(None, doc="per-pixel spectral indices alpha: a HEALPix FITS "
                                    "map, or a construction name ('brightness_latitude')")
    index_curvature: float = setting(0.0, doc="curvature k of T ~ nu^(alpha + k ln(nu / "
                                     "ref_freq_mhz)); 0: a pure power law")
    cmb_handling: Literal["subtract", "include"] = setting(
        "subtract", doc="'subtract': scale (T - T_CMB) and add T_CMB back; 'include': scale T")
    t_cmb_k: float = setting(2.725, doc="CMB temperature", unit="K", ge=0)
    map_zero_level_k: float = setting(0.0, doc="constant added to the map before use", unit="K")
    frame: Literal["auto", "galactic", "equatorial"] = setting(
        "auto", doc="frame of the map; 'auto' reads COORDSYS from the header (default galactic)")
    ordering: Literal["auto", "RING", "NESTED"] = setting(
        "auto", doc="pixel ordering; 'auto' reads ORDERING from the header")
    fill: Literal["error", "mean", "neighbours"] = setting(
        "error", doc="what to do with UNSEEN/NaN pixels")
    nside: int = setting(64, doc="working HEALPix resolution (maps are regridded to it)", gt=0)

    def check(self, prefix: str) -> None:
        """nside is a power of 2."""
        require_power_of_two(self.nside, f"{prefix}.nside")


@dataclass(frozen=True)
class SiteConfig:
    """Observing site."""

    latitude_deg: float = setting(45.0, doc="geodetic latitude", unit="deg", ge=-90, le=90)


@dataclass(frozen=True)
class BeamConfig:
    """Beam of the instrument (single element or designed station)."""

    kind: str = setting("gaussian", doc="beam model: gaussian, dipole, halfwave_dipole, "
                        "isotropic, lpda, embedded, station, file, an eorinfer.beams entry "
                        "point or 'package.module:Name'")
    theta_b_deg: float = setting(15.0, doc="Gaussian width (sigma) in zenith angle at ref freq",
                                 unit="deg", gt=0, lt=90)
    ref_freq_mhz: float = setting(75.0, doc="reference frequency of theta_b", unit="MHz", gt=0)
    width_index: float = setting(0.0, doc="theta_b(nu) = theta_b (nu/ref)^(-width_index)")
    height_m: float = setting(0.0, doc="dipole height above the ground plane (0 = lambda/4 at "
                              "each frequency)", unit="m", ge=0)
    dipole_length_m: float = setting(1.0, doc="short-dipole length (for 'dipole')", unit="m",
                                     gt=0)
    element: str = setting("lpda", doc="element pattern of a 'station' beam (a beam kind "
                           "other than station)")
    file: str | None = setting(None, doc="beam cube (HEALPix FITS, one map per frequency)")
    lpda_longest_dipole_m: float = setting(1.236, doc="longest LPDA dipole", unit="m", gt=0)
    lpda_tau: float = setting(0.88, doc="LPDA scale factor tau", gt=0, lt=1)
    lpda_sigma: float = setting(0.07, doc="LPDA spacing factor sigma", gt=0)
    lpda_n_elements: int = setting(10, doc="number of LPDA dipoles", ge=2)
    lpda_height_m: float = setting(1.0, doc="height of the longest dipole above ground", unit="m",
                                   ge=0)
    lpda_wire_radius_m: float = setting(0.005, doc="radius of the LPDA dipole wires", unit="m",
                                        gt=0)
    lpda_ground: Literal["perfect", "none"] = setting(
        "perfect", doc="LPDA over a perfectly conducting ground plane, or in free space")
    lpda_feeder_z0_ohm: float = setting(100.0, doc="impedance of the crossed LPDA feed line",
                                        unit="ohm", gt=0)
    lpda_termination: Literal["open", "matched"] = setting(
        "open", doc="feed-line end at the longest LPDA dipole: open, or a 1/Z0 shunt load")
    lpda_segment_m: float = setting(0.05, doc="longest NEC segment on an LPDA dipole", unit="m",
                                    gt=0)
    lpda_theta_step_deg: float = setting(1.0, doc="zenith-angle step of the NEC pattern grid "
                                         "(must divide 90)", unit="deg", gt=0, le=30)
    lpda_phi_step_deg: float = setting(2.0, doc="azimuth step of the NEC pattern grid (must "
                                       "divide 90)", unit="deg", gt=0, le=30)
    embedded_k: int = setting(3, doc="'embedded': side k of the k x k neighbourhood of LPDAs in "
                              "each NEC run (odd; 1 = the isolated LPDA, no coupling)", ge=1)
    embedded_load_ohm: float = setting(100.0, doc="'embedded': load terminating the other "
                                       "antennas' ports (the LNA input impedance)", unit="ohm",
                                       gt=0)
    embedded_spacing_m: float = setting(1.5, doc="'embedded': grid spacing of the neighbours "
                                        "(keep equal to array.spacing_m)", unit="m", gt=0)
    embedded_grid_size: int = setting(13, doc="'embedded': grid side s (keep equal to "
                                      "array.size); beam.kind = 'embedded' is the centre "
                                      "antenna's pattern, a station gives each antenna its "
                                      "own k x k field (needs PyNEC)", ge=1)
    embedded_load_file: str | None = setting(None, doc="'embedded': text file 'freq_MHz R_ohm "
                                             "X_ohm' of the load per channel (the impedance "
                                             "the antenna terminals see), interpolated "
                                             "linearly; in place of embedded_load_ohm")
    embedded_segment_m: float = setting(0.1, doc="'embedded': longest NEC segment on each "
                                        "LPDA dipole of the neighbourhood (in place of "
                                        "lpda_segment_m; see docs/coupling.md)", unit="m",
                                        gt=0)
    cache_dir: str | None = setting(None, doc="cache for NEC patterns (default: user cache)")

    def check(self, prefix: str) -> None:
        """``kind`` and ``element``: built-in names (free) or plug-ins keeping the contract."""
        dot = f"{prefix}." if prefix else ""
        beams.validate(self.kind, f"{dot}kind")
        if self.element == "station":
            raise ConfigError(f"{dot}element", self.element, "a single-element beam kind: "
                              f"{', '.join(n for n in beams.names() if n != 'station')} or "
                              "'package.module:Name'")
        if self.kind == "station":
            beams.validate(self.element, f"{dot}element")


@dataclass(frozen=True)
class ObservationConfig:
    """Drift-scan observation."""

    lst_bins: int = setting(0, doc="number of LST bins; 0 = the 24 h average", ge=0)
    lst_samples_per_bin: int = setting(
        1, doc="instants averaged in each LST bin (1 = the bin centre only)", ge=1)
    integration_days: float = setting(10.0, doc="total integration time tau", unit="day", gt=0)
