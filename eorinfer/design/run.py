"""Design driver: a configuration in, a :class:`~eorinfer.products.design.DesignProduct` out.

:func:`run_design` builds the layout, the target and the element pattern, optimises the
weights of every channel (IDFT, PSO or the fast optimiser, see ``design.optimizer`` and
``design.coupling``), prunes redundant baselines and computes eta_max when the pruning and
noise modules are available, and returns the product. With ``outdir`` it checkpoints every
finished channel to ``design_checkpoint.npz`` (atomically), so a killed run resumes without
redoing them.

Channel coupling (``design.coupling``, fast optimiser)
------------------------------------------------------
- ``independent``: each channel alone from its own least-squares start (parallel).
- ``warm_start``: channels in increasing frequency, each started from the previous solution,
  with the optional beam-change penalty ``design.smoothness`` (sequential).
- ``joint`` (default): the warm-start solutions are projected on Legendre polynomials of
  frequency of degree ``design.joint_degree`` and refined jointly over all channels, so the
  weights and the beam vary smoothly with frequency (DESIGN.md, "A lesson from probing the
  design").
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config.core import to_dict
from eorinfer.design.layouts import Layout, make_layout
from eorinfer.design.objective import (
    ChannelProblem,
    PixelSet,
    build_problem,
    fold_quadrant,
    full_pixels,
)
from eorinfer.design.optimise import (
    EtaPenalty,
    SensitivityConstraint,
    amplitude_lstsq,
    idft_guess,
    solve_channel,
    solve_joint,
    solve_sequence,
)
from eorinfer.design.parallel import imap_channels
from eorinfer.products.design import DesignProduct, read_design
from eorinfer.design.targets import make_target
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import hemisphere
from eorinfer.utils.io import atomic_write_with
from eorinfer.utils.mpi import mpi_rank
from eorinfer.utils.provenance import config_hash
from eorinfer.utils.random import spawn

CHECKPOINT = "design_checkpoint.npz"
NORMALISATION = ("P~ = P / P(zenith) and the target = 1 at the zenith; f = sum_k Omega_k "
                 "(P~_k - P_hat_k)^2 over the upper hemisphere (sr)")


class RotatedElement(Beam):
    """An element pattern rotated about the zenith by ``angle_deg`` (east towards north).

    P_rot(n) = P(R^-1 n), with R the rotation by ``angle_deg`` about the vertical axis.

    Parameters
    ----------
    element : Beam
    angle_deg : float
    """

    def __init__(self, element: Beam, angle_deg: float) -> None:
        self.element = element
        self.angle_deg = float(angle_deg)
        self.label = f"{getattr(element, 'label', 'element')} rotated by {angle_deg:g} deg"

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power of the rotated element, shape (n_freq, n_dir)."""
        a = np.deg2rad(self.angle_deg)
        c, s = np.cos(a), np.sin(a)
        n = np.asarray(n, float)
        back = np.stack([c * n[:, 0] + s * n[:, 1], -s * n[:, 0] + c * n[:, 1], n[:, 2]], 1)
        return self.element.power(freq_mhz, back)


def element_beam(cfg: Any) -> Beam:
    """The element pattern of the design: ``beam.element`` built by the beam factory.

    Rotated about the zenith by ``array.element_rotation_deg`` when that is non-zero.
    """
    from eorinfer.beam.factory import make_element

    elem = make_element(dataclasses.replace(cfg.beam, kind=cfg.beam.element))
    angle = float(getattr(cfg.array, "element_rotation_deg", 0.0))
    return RotatedElement(elem, angle) if angle % 360 else elem


def _check_freqs(freq_mhz: FloatArray) -> FloatArray:
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ConfigError("freqs", f.tolist(), "channel frequencies > 0 MHz")
    return f


def _pixels(layout: Layout, element: Beam, freq_mhz: FloatArray,
            nside: int) -> tuple[PixelSet, bool]:
    """Objective pixels, folded to one quadrant when layout and element allow it exactly."""
    hemi = hemisphere(nside)
    if not (layout.kind in ("grid", "line") and layout.symmetric):
        return full_pixels(hemi.n, hemi.domega_sr), False
    probe = freq_mhz[[0, len(freq_mhz) // 2, -1]]
    n = hemi.n
    mirrors = [n * np.array([-1, 1, 1]), n * np.array([1, -1, 1])]
    g = element.power(probe, n)
    for m in mirrors:
        if not np.allclose(element.power(probe, m), g, rtol=1e-6, atol=1e-9 * g.max()):
            return full_pixels(hemi.n, hemi.domega_sr), False
    return fold_quadrant(hemi.n, hemi.domega_sr)[0], True


def _problem(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
             target: FloatArray) -> ChannelProblem:
    if not g2z > 0:
        raise InputError(f"design: the element power at the zenith is {g2z} at {freq} MHz; "
                         "the objective normalises to the zenith value and needs it > 0")
    return build_problem(layout, freq, pixels, g2, g2z, target)


def _fast_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
              target: FloatArray, max_iter: int, eta_penalty: float,
              eta: EtaPenalty | None, sensitivity: SensitivityConstraint | None = None) -> tuple:
    prob = _problem(layout, freq, pixels, g2, g2z, target)
    sol = solve_channel(prob, amplitude_lstsq(prob), max_iterations=max_iter, eta=eta,
                        eta_penalty=eta_penalty, sensitivity=sensitivity)
    return sol.theta, sol.objective, sol.seconds, sol.nfev


def _pso_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
             target: FloatArray, options: dict[str, Any], rng: np.random.Generator) -> tuple:
    from eorinfer.design.pso import PSO

    prob = _problem(layout, freq, pixels, g2, g2z, target)
    pso = PSO(prob, n_particles=options["particles"], c1=options["c1"], c2=options["c2"],
              w=options["w"], spread=options["spread"])
    res = pso.run(idft_guess(prob), options["iterations"], rng=rng)
    return res.theta, res.objective, res.seconds, res.nfev


def _idft_job(layout: Layout, freq: float, pixels: PixelSet, g2: FloatArray, g2z: float,
              target: FloatArray) -> tuple:
    t0 = time.perf_counter()
    prob = _problem(layout, freq, pixels, g2, g2z, target)
    theta = idft_guess(prob)
    return theta, float(prob.objective(theta)), time.perf_counter() - t0, 1


@dataclass(frozen=True)
class DesignSetup:
    """Everything a design run optimises over (for benchmarks, tests and notebooks).

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_chan,)
    layout : Layout
    element : Beam
    pixels : PixelSet
    problems : list of ChannelProblem
        One per channel.
    folded : bool
        Whether the quadrant fold is used.
    """

    freq_mhz: FloatArray
    layout: Layout
    element: Beam
    pixels: PixelSet
    problems: list
    folded: bool


def build_setup(cfg: Any, element: Beam | None = None) -> DesignSetup:
    """Layout, element, pixels and per-channel problems of ``cfg`` (no optimisation)."""
    freq = _check_freqs(cfg.freqs.grid())
    layout = make_layout(cfg.array)
    elem = element if element is not None else element_beam(cfg)
    pixels, folded = _pixels(layout, elem, freq, cfg.design.nside)
    g2 = elem.power(freq, pixels.n)
    g2z = elem.power(freq, np.array([[0.0, 0.0, 1.0]]))[:, 0]
    target = make_target(cfg.design)(pixels.n)
    problems = [_problem(layout, float(f), pixels, g2[i], float(g2z[i]), target)
                for i, f in enumerate(freq)]
    return DesignSetup(freq, layout, elem, pixels, problems, folded)


class _Checkpoint:
    """Per-channel results in ``design_checkpoint.npz``, keyed by the configuration hash."""

    def __init__(self, outdir: str | Path | None, key: str, n_chan: int, n_free: int) -> None:
        self.path = None if outdir is None else Path(outdir) / CHECKPOINT
        self.key = key
        self.theta = np.full((n_chan, n_free), np.nan)
        self.info = np.full((n_chan, 3), np.nan)  # objective, seconds, nfev
        self.stage = "channels"
        if self.path is not None and self.path.is_file():
            with np.load(self.path, allow_pickle=False) as data:
                if str(data["key"]) == key and data["theta"].shape == self.theta.shape:
                    self.theta, self.info = data["theta"], data["info"]
                    self.stage = str(data["stage"])

    def done(self, i: int) -> bool:
        return bool(np.all(np.isfinite(self.theta[i])))

    def put(self, i: int, theta: FloatArray, objective: float, seconds: float,
            nfev: int) -> None:
        self.theta[i] = theta
        self.info[i] = (objective, seconds, nfev)
        self.save()

    def save(self) -> None:
        if self.path is None or mpi_rank() != 0:  # under MPI only rank 0 writes
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, key=self.key, theta=self.theta, info=self.info, stage=self.stage)

        atomic_write_with(self.path, write)


def _save_npy(path: Path, array: FloatArray) -> None:
    with open(path, "wb") as fh:
        np.save(fh, array)


def _design_key(cfg: Any) -> str:
    body = {"freqs": to_dict(cfg.freqs), "array": to_dict(cfg.array),
            "design": to_dict(cfg.design), "element": cfg.beam.element,
            "beam": to_dict(cfg.beam), "sky": to_dict(cfg.sky), "site": to_dict(cfg.site)}
    body["design"].pop("workers", None)
    return config_hash(body)


def _prune(cfg: Any, layout: Layout, weights: FloatArray | None) -> tuple[np.ndarray,
                                                                           dict[str, Any]]:
    """Kept antennas from the pruning module (all kept where unavailable or not a grid)."""
    kept = np.ones(layout.n_antennas, bool)
    if layout.p is None or cfg.prune.strategy == "none":
        return kept, {}
    try:
        from eorinfer.design.pruning import prune
    except ImportError:
        return kept, {"prune": "pruning module not available"}
    res = prune(layout.p, layout.q, cfg.prune.strategy, order=cfg.prune.order,
                budget=cfg.prune.budget, weights=weights, seed=cfg.prune.seed)
    return np.asarray(res.kept, bool), {"prune": {"strategy": res.strategy,
                                                  "n_kept": int(res.n),
                                                  "n_baselines": int(res.n_baselines)}}


def _eta(layout: Layout, weights: FloatArray, kept: np.ndarray) -> FloatArray:
    """eta_max(freq) of the kept set from the noise module (NaN where unavailable)."""
    try:
        from eorinfer.design import noise
    except ImportError:
        return np.full(len(weights), np.nan)
    if layout.p is not None:
        eta = noise.eta_max(layout.p, layout.q, weights, kept)
    else:
        eta = noise.eta_max_positions(layout.x_m, layout.y_m, weights, kept)
    return np.atleast_1d(np.asarray(eta, float))


def _full_covariance(layout: Layout, sky_cov: FloatArray) -> FloatArray:
    """(n_freq, n_ant, n_ant) covariance from the lag form (grids) or as given."""
    if layout.p is not None and sky_cov.shape[1] != layout.n_antennas:
        from eorinfer.design.baselines import grid_frame

        kp, kq = grid_frame(layout.p, layout.q).lag_index()
        return sky_cov[:, kp, kq]
    return sky_cov


def weight_change(weights: FloatArray) -> FloatArray:
    """Channel-to-channel change of the weights, |w_c/|w_c| - w_c-1/|w_c-1||, shape (n_freq,).

    The first channel gets 0. The weights are compared after normalising each channel to unit
    norm (the overall scale is a gauge).

    Parameters
    ----------
    weights : ndarray, shape (n_freq, n_ant)

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    w = np.asarray(weights, float)
    u = w / np.linalg.norm(w, axis=1, keepdims=True)
    out = np.zeros(len(w))
    if len(w) > 1:
        d = u[1:] - u[:-1]
        out[1:] = np.linalg.norm(d, axis=1)
    return out


def design_noise(cfg: Any, layout: Any, weights: FloatArray, kept: np.ndarray,
                 sky_cov: FloatArray, freq_mhz: FloatArray,
                 element: Beam | None = None) -> dict[str, FloatArray]:
    """Exact noise of a design: sky efficiency, noise factors of both paradigms, T_ant.

    With ``design.noise_lst_bins`` = n > 0 the 24 h mean-sky ``sky_cov`` is replaced by n
    per-LST covariances and the variance is their day mean (the exact 24 h figure).

    Returns
    -------
    dict
        ``sky_efficiency``, ``noise_factor`` (correlation paradigm of the kept antennas),
        ``noise_factor_dbf`` (full DBF array), ``t_ant_k``, ``receiver_temperature_k``,
        each of shape (n_freq,).
    """
    from eorinfer.design.exact_noise import (
        exact_noise_for,
        receiver_temperature,
        sky_covariance_for,
    )

    n_lst = int(getattr(cfg.design, "noise_lst_bins", 0))
    if n_lst > 0:
        sky_cov = sky_covariance_for(cfg, layout, freq_mhz, element, n_lst=n_lst)
    t_rcv = receiver_temperature(cfg.noise.receiver_temperature_k, freq_mhz)
    corr = exact_noise_for(layout, weights, kept, sky_cov, t_rcv, "correlation")
    dbf = exact_noise_for(layout, weights, kept, sky_cov, t_rcv, "dbf")
    return {"sky_efficiency": corr.sky_efficiency, "noise_factor": corr.noise_factor,
            "noise_factor_dbf": dbf.noise_factor, "t_ant_k": corr.t_ant_k,
            "receiver_temperature_k": t_rcv}


def run_design(cfg: Any, *, progress: bool = False, outdir: str | Path | None = None,
               element: Beam | None = None) -> DesignProduct:
    """Design the antenna weights of every channel of ``cfg``.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``freqs``, ``array``, ``design``, ``beam.element`` (and ``beam.*`` element
        settings) and ``prune``. With ``design.file`` set, that design.nc is read, checked
        against the configuration and returned instead.
    progress : bool
        Print one line per finished channel on stderr.
    outdir : path, optional
        Folder for the resume checkpoint (``design_checkpoint.npz``).
    element : Beam, optional
        Element pattern to use instead of the one ``beam.element`` describes.

    Returns
    -------
    DesignProduct
        weights (freq, antenna) with w_ref = 1, layout, kept antennas, eta_max (NaN when the
        noise module is unavailable), per-channel objective and max_dev_db, settings, timings.
    """
    if cfg.design.file:
        product = read_design(cfg.design.file)
        check_design_matches(product, cfg)
        return product
    t_start = time.perf_counter()
    dcfg = cfg.design
    freq = _check_freqs(cfg.freqs.grid())
    layout = make_layout(cfg.array)
    target_fn = make_target(dcfg)
    elem = element if element is not None else element_beam(cfg)
    pixels, folded = _pixels(layout, elem, freq, dcfg.nside)
    g2 = elem.power(freq, pixels.n)
    g2z = elem.power(freq, np.array([[0.0, 0.0, 1.0]]))[:, 0]
    target = target_fn(pixels.n)

    from eorinfer.design.exact_noise import sky_covariance_for

    sky_cov = sky_covariance_for(cfg, layout, freq, elem)
    sens: list[SensitivityConstraint | None] = [None] * len(freq)
    if dcfg.min_sky_efficiency > 0 and dcfg.optimizer == "fast":
        full = _full_covariance(layout, sky_cov)
        sens = [SensitivityConstraint.from_covariance(layout, full[i], dcfg.min_sky_efficiency)
                for i in range(len(freq))]
    t_setup = time.perf_counter() - t_start

    kept_pre, prune_info = None, {}
    eta_pen = None
    if dcfg.eta_penalty > 0:
        if cfg.prune.strategy in ("greedy", "search"):  # weight-independent: prune first
            kept_pre, prune_info = _prune(cfg, layout, None)
        eta_pen = EtaPenalty.from_layout(layout, kept_pre)
    ckpt = _Checkpoint(outdir, _design_key(cfg), len(freq), layout.n_free)
    todo = [i for i in range(len(freq)) if not ckpt.done(i)]
    base = [(layout, float(freq[i]), pixels, g2[i], float(g2z[i]), target) for i in todo]
    coupling = dcfg.coupling if dcfg.optimizer == "fast" else "independent"
    t0 = time.perf_counter()

    def report(i: int) -> None:
        if progress:
            import sys

            print(f"design: {freq[i]:g} MHz  f = {ckpt.info[i, 0]:.3e} sr  "
                  f"({ckpt.info[i, 1]:.2f} s)", file=sys.stderr, flush=True)

    if dcfg.optimizer == "idft":
        jobs = [(*b,) for b in base]
        fn = _idft_job
    elif dcfg.optimizer == "pso":
        opts = {"particles": dcfg.pso_particles, "iterations": dcfg.pso_iterations,
                "c1": dcfg.pso_c1, "c2": dcfg.pso_c2, "w": dcfg.pso_w,
                "spread": dcfg.pso_spread}
        rngs = spawn(dcfg.seed, len(freq))
        jobs = [(*b, opts, rngs[i]) for b, i in zip(base, todo)]
        fn = _pso_job
    else:
        jobs = [(*b, dcfg.max_iterations, dcfg.eta_penalty, eta_pen, sens[i])
                for b, i in zip(base, todo)]
        fn = _fast_job
    if coupling == "independent":
        for k, (theta, obj, secs, nfev) in imap_channels(fn, jobs, workers=dcfg.workers):
            ckpt.put(todo[k], theta, obj, secs, nfev)
            report(todo[k])
    problems = [_problem(layout, float(f), pixels, g2[i], float(g2z[i]), target)
                for i, f in enumerate(freq)]
    if coupling in ("warm_start", "joint"):
        eta = eta_pen
        order = list(range(len(freq)))[::-1] if dcfg.sweep == "down" else list(range(len(freq)))
        start = [ckpt.theta[i] if ckpt.done(i) else None for i in order]
        seq = solve_sequence([problems[i] for i in order], max_iterations=dcfg.max_iterations,
                             smoothness=dcfg.smoothness, eta=eta, eta_penalty=dcfg.eta_penalty,
                             start=start, sensitivity=[sens[i] for i in order],
                             weight_smoothness=dcfg.weight_smoothness)
        for i, sol in zip(order, seq):
            if not ckpt.done(i):
                ckpt.put(i, sol.theta, sol.objective, sol.seconds, sol.nfev)
                report(i)
    t_channels = time.perf_counter() - t0
    thetas = ckpt.theta.copy()
    joint_info: dict[str, Any] = {}
    t_joint = 0.0
    if coupling == "joint" and len(freq) > 1:
        tj = time.perf_counter()
        if ckpt.stage == "joint_done" and Path(str(ckpt.path) + ".joint.npy").is_file():
            thetas = np.load(str(ckpt.path) + ".joint.npy")
        else:
            thetas, state = solve_joint(problems, freq, thetas, degree=dcfg.joint_degree,
                                        max_iterations=dcfg.max_iterations,
                                        sensitivity=None if sens[0] is None else sens)
            joint_info = {"iterations": state.iteration, "cost": state.cost,
                          "degree": min(dcfg.joint_degree, len(freq) - 1)}
            if ckpt.path is not None:
                atomic_write_with(Path(str(ckpt.path) + ".joint.npy"),
                                  lambda tmp: _save_npy(tmp, thetas))
                ckpt.stage = "joint_done"
                ckpt.save()
        t_joint = time.perf_counter() - tj
    objective = np.array([p.objective(t) for p, t in zip(problems, thetas)])
    max_dev = np.array([p.max_dev_db(t, dcfg.main_lobe_db) for p, t in zip(problems, thetas)])
    weights = layout.expand(thetas)
    tp = time.perf_counter()
    if kept_pre is None:
        kept, prune_info = _prune(cfg, layout, weights)
    else:
        kept = kept_pre
    eta = _eta(layout, weights, kept)
    noise = design_noise(cfg, layout, weights, kept, sky_cov, freq, elem)
    t_prune = time.perf_counter() - tp
    settings = {"array": to_dict(cfg.array), "design": to_dict(dcfg),
                "element": getattr(elem, "label", type(elem).__name__),
                "target": target_fn.label, "normalisation": NORMALISATION,
                "n_free": layout.n_free, "n_pixels": len(pixels.omega),
                "quadrant_fold": folded, "coupling": coupling, "joint": joint_info,
                # w_ref = 1 is a gauge; a huge max |w| flags an optimum with w_ref -> 0
                # (superdirective weights that are fragile against gain errors)
                "max_abs_weight": np.abs(weights).max(axis=1).tolist(),
                "sweep": dcfg.sweep if coupling in ("warm_start", "joint") else None,
                "sky_for_exact_noise": getattr(cfg.sky, "map", None) or "analytic",
                "latitude_deg": cfg.site.latitude_deg,
                **prune_info}
    timings = {"total_s": time.perf_counter() - t_start, "setup_s": t_setup,
               "channels_s": t_channels, "joint_s": t_joint, "prune_eta_s": t_prune,
               "per_channel_s": ckpt.info[:, 1].tolist(),
               "per_channel_nfev": ckpt.info[:, 2].tolist()}
    return DesignProduct(
        freq_mhz=freq, weights=weights, x_m=layout.x_m, y_m=layout.y_m, kept=kept,
        eta_max=eta, p=layout.p, q=layout.q, objective=objective, max_dev_db=max_dev,
        weight_change=weight_change(weights), **noise,
        layout=layout.kind, size=layout.size, spacing_m=layout.spacing_m,
        optimizer=dcfg.optimizer if dcfg.optimizer != "fast" else f"fast/{coupling}",
        settings=settings, timings=timings)


def check_design_matches(product: DesignProduct, cfg: Any) -> None:
    """Raise unless ``product`` was made for the layout and channels of ``cfg``.

    Raises
    ------
    ConfigError
        Naming the first mismatch (layout kind, grid size, spacing, number of antennas,
        positions or frequency channels).
    """
    acfg = cfg.array
    src = cfg.design.file or "design.nc"
    if product.layout != acfg.layout:
        raise ConfigError("array.layout", acfg.layout,
                          f"{product.layout!r}, the layout of {src}")
    if acfg.layout in ("grid", "grid_free", "line"):
        if product.size != acfg.size:
            raise ConfigError("array.size", acfg.size, f"{product.size}, the grid size of {src}")
        if not np.isclose(product.spacing_m, acfg.spacing_m):
            raise ConfigError("array.spacing_m", acfg.spacing_m,
                              f"{product.spacing_m} m, the spacing of {src}")
    if acfg.layout == "random_circle" and product.n_antennas != acfg.n_antennas:
        raise ConfigError("array.n_antennas", acfg.n_antennas,
                          f"{product.n_antennas}, the number of antennas in {src}")
    layout = make_layout(acfg)
    if layout.n_antennas != product.n_antennas or not (
            np.allclose(layout.x_m, product.x_m, atol=1e-6)
            and np.allclose(layout.y_m, product.y_m, atol=1e-6)):
        raise ConfigError("array", acfg.layout, f"the antenna positions stored in {src}")
    freq = cfg.freqs.grid()
    if freq.shape != product.freq_mhz.shape or not np.allclose(freq, product.freq_mhz):
        raise ConfigError("freqs", f"{freq.min():g}-{freq.max():g} MHz ({freq.size} channels)",
                          f"the channels of {src}: {product.freq_mhz.min():g}-"
                          f"{product.freq_mhz.max():g} MHz ({product.freq_mhz.size} channels)")


def chromaticity_check(cfg: Any, product: DesignProduct, element: Beam | None = None, *,
                       degrees: tuple[int, ...] = (3, 7)) -> dict[str, Any]:
    """Log-polynomial residuals of the simulated 24 h spectrum, array against element alone.

    The sky (``[sky]``), the site latitude (``[site]``) and the 24 h drift-scan average of the
    simulator (:func:`eorinfer.drift.average.drift_average`) are used with (a) the designed
    station beam (:class:`eorinfer.beam.station.StationBeam` with the product's weights) and
    (b) the element alone; each spectrum is fitted by a degree-n polynomial in
    (ln nu, ln T) and the rms of T - exp(poly) is reported.

    Parameters
    ----------
    cfg : AnalysisConfig
    product : DesignProduct
    element : Beam, optional
        Element pattern (default: ``beam.element``).
    degrees : tuple of int
        Polynomial degrees.

    Returns
    -------
    dict
        ``{"array": {"3": rms_K, "7": rms_K}, "element": {...}, "sky": label}``.
    """
    from eorinfer.beam.station import StationBeam
    from eorinfer.drift.average import drift_average
    from eorinfer.foreground.logpoly import fit_logpoly
    from eorinfer.sky.factory import make_sky

    elem = element if element is not None else element_beam(cfg)
    sky = make_sky(cfg.sky)
    station = StationBeam(elem, product.x_m, product.y_m, product.weights, product.freq_mhz)
    out: dict[str, Any] = {"sky": getattr(sky, "label", "sky"),
                           "latitude_deg": cfg.site.latitude_deg}
    for name, beam in (("array", station), ("element", elem)):
        t = drift_average(beam, sky, product.freq_mhz, cfg.site.latitude_deg)
        out[name] = {str(d): fit_logpoly(product.freq_mhz, t, d).rms_k for d in degrees
                     if product.freq_mhz.size > d + 1}
    return out
