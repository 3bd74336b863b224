"""Embedded LPDA element patterns: cost per channel and convergence in k (issue #26).

For the centre antenna of the 13 x 13 grid (1.5 m spacing, neighbours loaded in 100 ohm) at a
few channels, with k = 1 (isolated), 3 and 5, prints the NEC time per channel, the pattern
difference in dB against the largest k (max and solid-angle rms over zenith angles <= 60 deg),
the L1 deviation of the normalised beams, and sky-averaged numbers: radiation efficiency
(int G dOmega / 4 pi = 1 - the fraction dissipated in the neighbours' loads), zenith gain,
beam solid angle int G dOmega / G_max, and the embedded input impedance. Then the edge and
corner classes of k = 3 against the interior one, and the interior one with other loads,
at the middle channel.

    python benchmarks/bench_embedded.py [--ks 1,3,5] [--freqs 50,75,100] [--cache DIR]
    python benchmarks/bench_embedded.py --speedup --freqs 60,70,80,90   # 1 vs 2 processes
    mpiexec -n 2 python benchmarks/bench_embedded.py --speedup --freqs 60,70,80,90

The numbers are in docs/coupling.md.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from scipy.integrate import trapezoid

from eorinfer.beam.embedded import EmbeddedElementBeam
from eorinfer.beam.nec import NecPattern


def sky_numbers(pat: NecPattern, f: int = 0) -> dict[str, float]:
    """Radiation efficiency, zenith gain (dBi), beam solid angle (sr) of channel f."""
    th, ph = np.radians(pat.theta_deg), np.radians(pat.phi_deg)
    g = pat.gain[f]
    total = trapezoid(trapezoid(g, ph, axis=1) * np.sin(th), th)
    return {"eff": total / (4 * np.pi), "zenith_dbi": 10 * np.log10(g[0, 0]),
            "omega_sr": total / g.max(), "z_in": complex(pat.impedance_ohm[f])}


def differences(a: NecPattern, b: NecPattern, f: int = 0,
                max_theta_deg: float = 60.0) -> dict[str, float]:
    """Max and rms |10 log10(G_a / G_b)| (theta <= max_theta) and the L1 normalised deviation."""
    th, ph = np.radians(a.theta_deg), np.radians(a.phi_deg)
    ga, gb = a.gain[f], b.gain[f]
    sel = a.theta_deg <= max_theta_deg
    db = 10 * np.log10(ga[sel] / gb[sel])
    w = np.sin(th[sel])[:, None] * np.ones_like(db)
    w[0] = 1e-12  # the zenith row is one point
    rms = float(np.sqrt(np.sum(w * db**2) / np.sum(w)))

    def integ(x: np.ndarray) -> float:
        return float(trapezoid(trapezoid(x, ph, axis=1) * np.sin(th), th))

    l1 = integ(np.abs(ga / integ(ga) - gb / integ(gb)))
    return {"max_db": float(np.max(np.abs(db))), "rms_db": rms, "l1": l1}


def main() -> None:
    """Run the convergence table and the edge comparison."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ks", default="1,3,5")
    ap.add_argument("--freqs", default="50,75,100")
    ap.add_argument("--cache", default=None, help="pattern cache (default: a temporary one)")
    ap.add_argument("--chromaticity", action="store_true",
                    help="only the 24 h Haslam spectrum residuals of k = 1 and each --ks > 1 "
                    "(centre antenna, 50-110 MHz)")
    ap.add_argument("--step", type=float, default=1.0,
                    help="channel step of --chromaticity in MHz (default 1)")
    ap.add_argument("--speedup", action="store_true",
                    help="only time precompute() of k = 3 on 1 and 2 processes (or MPI ranks)")
    args = ap.parse_args()
    if args.speedup:
        speedup([float(f) for f in args.freqs.split(",")])
        return
    if args.chromaticity:
        chromaticity([int(k) for k in args.ks.split(",")], args.cache, step_mhz=args.step)
        return
    ks = [int(k) for k in args.ks.split(",")]
    freqs = [float(f) for f in args.freqs.split(",")]
    cache = args.cache or tempfile.mkdtemp(prefix="emb-bench-")
    pats: dict[tuple[int, float], NecPattern] = {}
    for k in ks:
        beam = EmbeddedElementBeam(k=k, cache_dir=cache)
        for f in freqs:
            t0 = time.perf_counter()
            pats[k, f] = beam.class_pattern(beam.classes[0], [f])
            dt = time.perf_counter() - t0
            s = sky_numbers(pats[k, f])
            print(f"k={k} f={f:5.1f} MHz  {dt:7.1f} s/channel  eff={s['eff']:.4f}  "
                  f"G_zen={s['zenith_dbi']:+.3f} dBi  Omega={s['omega_sr']:.4f} sr  "
                  f"Z_in={s['z_in']:.2f} ohm", flush=True)
    for i, ka in enumerate(ks):
        for kb in ks[i + 1:]:
            for f in freqs:
                d = differences(pats[ka, f], pats[kb, f])
                print(f"k={ka} vs k={kb} f={f:5.1f}: max {d['max_db']:.3f} dB, rms "
                      f"{d['rms_db']:.3f} dB (theta <= 60), L1 {d['l1']:.4f}", flush=True)
    edge_compare(cache, freqs[len(freqs) // 2])
    load_sweep(cache, freqs[len(freqs) // 2])


def chromaticity(ks: list[int], cache: str | None, nside: int = 32,
                 step_mhz: float = 1.0) -> None:
    """Log-polynomial residuals (degree 3, 5, 7) of the centre antenna's 24 h Haslam spectrum.

    The sky, site and spectrum are those of ``benchmarks/bench_nec.py`` (45 deg N, alpha =
    -2.7, 50-110 MHz in 1 MHz channels), so k = 1 reproduces docs/element.md's row.
    """
    import healpy as hp
    from bench_nec import HASLAM, drift_spectrum, lst_averaged_sky

    from eorinfer.foreground.logpoly import fit_logpoly
    from eorinfer.geometry import hemisphere

    freq = np.arange(50.0, 110.0 + 0.5 * step_mhz, step_mhz)
    hemi = hemisphere(nside)
    tbar = lst_averaged_sky(hp.read_map(str(HASLAM)), hemi.n, 45.0)
    cache = cache or tempfile.mkdtemp(prefix="emb-chrom-")
    for k in ks:
        beam = EmbeddedElementBeam(k=k, cache_dir=cache)
        t0 = time.perf_counter()
        beam.precompute(freq, classes=beam.classes[:1])
        dt = time.perf_counter() - t0
        t_ant = drift_spectrum(beam.power(freq, hemi.n), tbar, freq)
        rms = [fit_logpoly(freq, t_ant, d).rms_k for d in (3, 5, 7)]
        print(f"k={k} centre antenna, nside {nside}: residual rms degree 3 {1e3 * rms[0]:.1f} "
              f"mK, degree 5 {1e3 * rms[1]:.1f} mK, degree 7 {1e3 * rms[2]:.2f} mK "
              f"(NEC {dt:.0f} s for {freq.size} channels)", flush=True)


def speedup(freqs: list[float]) -> None:
    """Wall time of precompute() for the four k = 3 classes, 1 vs 2 processes (fresh caches).

    Under ``mpiexec -n 2`` only the MPI split is timed (each rank computes half the jobs).
    """
    from eorinfer.utils.mpi import get_mpi_comm, mpi_rank

    comm = get_mpi_comm()
    runs = [("mpi", 0)] if comm is not None else [("serial", 1), ("pool", 2)]
    for name, workers in runs:
        cache = tempfile.mkdtemp(prefix=f"emb-speed-{mpi_rank()}-")
        beam = EmbeddedElementBeam(k=3, cache_dir=cache)
        t0 = time.perf_counter()
        n = beam.precompute(freqs, workers=workers)
        dt = time.perf_counter() - t0
        if mpi_rank() == 0:
            print(f"precompute {name} (workers={workers}): {n} NEC runs in {dt:.1f} s "
                  f"({dt / n:.1f} s per run)", flush=True)


def load_sweep(cache: str, f: float) -> None:
    """The k = 3 interior pattern with other loads against the 100 ohm one."""
    ref = EmbeddedElementBeam(k=3, cache_dir=cache)
    base = ref.class_pattern(ref.classes[0], [f])
    for load in (10.0, 50.0, 200.0, 1e6):
        beam = EmbeddedElementBeam(k=3, load_ohm=load, cache_dir=cache)
        pat = beam.class_pattern(beam.classes[0], [f])
        d = differences(pat, base)
        print(f"k=3 interior f={f:g}: load {load:g} ohm vs 100 ohm: max {d['max_db']:.3f} dB, "
              f"rms {d['rms_db']:.3f} dB, L1 {d['l1']:.4f}, eff={sky_numbers(pat)['eff']:.4f}",
              flush=True)


def edge_compare(cache: str, f: float) -> None:
    """Edge and corner classes of k = 3 against the interior (13 x 13 grid)."""
    beam = EmbeddedElementBeam(k=3, cache_dir=cache)
    inner = beam.class_pattern(beam.classes[0], [f])
    for cls in beam.classes[1:]:
        t0 = time.perf_counter()
        pat = beam.class_pattern(cls, [f])
        dt = time.perf_counter() - t0
        d = differences(pat, inner)
        s = sky_numbers(pat)
        print(f"k=3 class of {len(cls.offsets)} antennas ({len(cls.positions)} positions) "
              f"f={f:g}: {dt:.1f} s, vs interior max {d['max_db']:.3f} dB, rms "
              f"{d['rms_db']:.3f} dB, L1 {d['l1']:.4f}, eff={s['eff']:.4f}", flush=True)


if __name__ == "__main__":
    main()
