"""Configuration sections of the array design (weights, pruning)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from eorinfer.config.core import require_power_of_two, setting
from eorinfer.errors import ConfigError


@dataclass(frozen=True)
class ArrayConfig:
    """Antenna layout (see :mod:`eorinfer.design.layouts`)."""

    layout: Literal["grid", "grid_free", "line", "file", "random_circle"] = setting(
        "grid", doc="'grid': s x s with symmetric weights; 'grid_free': unconstrained weights "
        "(elements rotated by 45 deg); 'line': 1 x s on the meridian; 'file'; 'random_circle'")
    size: int = setting(13, doc="grid size s (odd, >= 3)", ge=1)
    spacing_m: float = setting(1.5, doc="grid spacing d", unit="m", gt=0)
    positions_file: str | None = setting(None, doc="text file of x_m y_m per antenna ('file')")
    n_antennas: int = setting(256, doc="antennas in 'random_circle'", ge=2)
    diameter_m: float = setting(35.0, doc="diameter of 'random_circle'", unit="m", gt=0)
    min_separation_m: float = setting(1.0, doc="minimum antenna separation in 'random_circle'",
                                      unit="m", ge=0)
    seed: int = setting(0, doc="seed of 'random_circle'")
    element_rotation_deg: float = setting(
        0.0, doc="rotation of every element about the zenith (from east towards north) in the "
        "design, e.g. 45 for the rotated-element grid", unit="deg")

    def check(self, prefix: str) -> None:
        """Grid layouts need an odd size >= 3; 'file' needs a positions file."""
        if self.layout in ("grid", "grid_free", "line") and (self.size < 3 or self.size % 2 == 0):
            raise ConfigError(f"{prefix}.size", self.size, "an odd integer >= 3")
        if self.layout == "file" and not self.positions_file:
            raise ConfigError(f"{prefix}.positions_file", self.positions_file,
                              "a text file of x_m y_m columns when layout = 'file'")


@dataclass(frozen=True)
class DesignConfig:
    """Antenna-weight design (Eq. fobj; see :mod:`eorinfer.design.objective`)."""

    target: Literal["gaussian", "profile"] = setting(
        "gaussian", doc="target station beam: Gaussian in zenith angle, or a tabulated profile")
    theta_b_deg: float = setting(15.0, doc="target Gaussian width in zenith angle", unit="deg",
                                 gt=0, lt=90)
    target_file: str | None = setting(None, doc="text file 'zenith_deg power' ('profile')")
    optimizer: Literal["fast", "pso", "idft"] = setting("fast", doc="weight optimiser")
    coupling: Literal["independent", "warm_start", "joint"] = setting(
        "warm_start", doc="channel coupling: each channel alone, warm starts along frequency, or "
        "weights as smooth polynomials of frequency fitted over all channels at once ('fast')")
    joint_degree: int = setting(8, doc="polynomial degree in frequency of the weights "
                                "('joint')", ge=0, le=20)
    nside: int = setting(32, doc="HEALPix resolution of the objective integral", gt=0)
    main_lobe_db: float = setting(-20.0, doc="main lobe = where the target exceeds this level "
                                  "(for the sidelobe metric)", unit="dB", lt=0)
    smoothness: float = setting(0.0, doc="penalty on the change of the normalised beam between "
                                "neighbouring channels (warm_start)", ge=0)
    eta_penalty: float = setting(0.0, doc="(legacy, indirect) penalty weight on the Appendix's "
                                 "eta_max^2 of the full array; prefer min_sky_efficiency", ge=0)
    min_sky_efficiency: float = setting(
        0.5, doc="sensitivity constraint of the fast optimiser and warning threshold: the sky "
        "efficiency epsilon = E[S_sky] / (sum w^2 T_ant) must be at least this in every channel "
        "(0 = no constraint); superdirective weights have epsilon << 1", ge=0)
    sweep: Literal["down", "up"] = setting(
        "down", doc="channel order of warm starts: 'down' starts at the highest frequency, where "
        "the beam is easiest, so no channel starts from a superdirective solution")
    weight_smoothness: float = setting(
        1e-7, doc="penalty nu on the relative weight change |w - w_prev|^2 / |w_prev|^2 from the "
        "neighbouring channel (warm_start, with min_sky_efficiency > 0)", ge=0)
    # 24 by default: the noise factor of the paper example's pruned array changes by at most
    # 3e-4 from 12 to 96 bins and 3e-5 from 24 to 96 (DBF 1e-4 / 1.3e-5); 0, the 24 h mean-sky
    # shortcut, is 2.2-3.2 % low (DBF 3.8-5.4 %). docs/design.md, "The exact noise over the day".
    noise_lst_bins: int = setting(
        24, doc="LST bins of the exact noise: the variance of the 24 h average is the day mean "
        "of the per-LST variances over this many bins (24: converged to 3e-5 on the paper "
        "example, about 3 s there); 0 = the 24 h mean-sky shortcut (2-5 % low, n times "
        "cheaper)", ge=0)
    max_weight_change: float = setting(
        0.05, doc="bound on the channel-to-channel change of the weights, "
        "|w_c/|w_c| - w_c-1/|w_c-1|| per channel step; larger steps are reported", gt=0)
    max_iterations: int = setting(200, doc="iteration cap of the fast optimiser", ge=1)
    pso_particles: int = setting(40, doc="PSO swarm size", ge=2)
    pso_iterations: int = setting(200, doc="PSO iterations", ge=1)
    pso_c1: float = setting(0.5, doc="PSO cognitive coefficient", ge=0)
    pso_c2: float = setting(0.3, doc="PSO social coefficient", ge=0)
    pso_w: float = setting(0.9, doc="PSO inertia", ge=0)
    pso_spread: float = setting(0.1, doc="initial swarm spread around the IDFT guess (relative "
                                "to the guess rms)", gt=0)
    workers: int = setting(0, doc="process-pool size (0 = all cores)", ge=0)
    seed: int = setting(0, doc="seed of stochastic optimisers")
    file: str | None = setting(None, doc="an existing design.nc: the station beam's weights and "
                               "the design the pipeline uses instead of designing (beam.design "
                               "before 0.2.0)")

    def check(self, prefix: str) -> None:
        """nside is a power of 2; a 'profile' target needs its file."""
        require_power_of_two(self.nside, f"{prefix}.nside")
        if self.target == "profile" and not self.target_file:
            raise ConfigError(f"{prefix}.target_file", self.target_file,
                              "a text file of 'zenith_deg power' rows when target = 'profile'")


@dataclass(frozen=True)
class PruneConfig:
    """Redundant-baseline pruning."""

    strategy: Literal["none", "greedy", "search", "budget"] = setting(
        "search", doc="pruning strategy ('search' is the best available; 'none' keeps all)")
    order: Literal["paper", "centre_out", "outside_in", "linear", "linear_reverse", "spiral",
                   "random"] = setting(
        "paper", doc="antenna order for greedy removal ('paper' = 'centre_out', 37 for s = 13)")
    budget: int | None = setting(None, doc="number of antennas kept in 'budget' mode", ge=1)
    seed: int = setting(0, doc="seed of randomised searches")
    search_attempts: int = setting(4, doc="failed repair attempts before 'search' stops", ge=0)
    search_iterations: int = setting(1000, doc="swaps per repair attempt of 'search'", ge=1)

    def check(self, prefix: str) -> None:
        """'budget' needs a budget."""
        if self.strategy == "budget" and self.budget is None:
            raise ConfigError(f"{prefix}.budget", self.budget,
                              "a number of antennas when strategy = 'budget'")
