"""Benchmark: drift-scan reductions against what a user would otherwise write, in one process.

Run: ``python benchmarks/bench_drift.py [--repeat N] [--map PATH] [--nside 16 64 128]``

1. 24 h average, 61 channels (50-110 MHz), chromatic Gaussian beam, 45 N, at each nside:
   - the baseline a user would write with numpy + healpy: the beam on the map's own pixels
     above the horizon at one LST, averaged over each ring (``reduceat``), and the ring sums of
     the reference map scaled per channel (a uniform spectral index);
   - the floor: ``np.exp`` over as many (channel, pixel) values as the baseline evaluates;
   - ``drift_average``. CPU-time medians of ``--repeat`` interleaved runs, the ratios
     eorinfer / baseline (target <= 1.0 at nside 64) and eorinfer / exp floor (target <= 2),
     and the maximum relative difference between the two paths.
   The brute-force loop over 720 LSTs stays as the correctness reference (run once).
2. 96 LST bins by the per-ring FFT vs the brute-force loop at the same 96 LSTs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import healpy as hp
import numpy as np

from eorinfer.beam.analytic import GaussianBeam
from eorinfer.config import load_config
from eorinfer.drift import brute_force_spectrum, drift_average, drift_lst, lst_bin_centres
from eorinfer.geometry import equatorial_to_topocentric
from eorinfer.sky import make_sky

HASLAM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "haslam408_nside64.fits"


def _timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def ring_pixel_average(beam, sky, freq, lat_deg):
    """The 24 h average as a user would write it with numpy and healpy (uniform index)."""
    nside = sky.nside
    theta, phi = hp.pix2ang(nside, np.arange(12 * nside**2))
    n = equatorial_to_topocentric(np.pi / 2 - theta, -phi, np.radians(lat_deg))
    start, count = hp.ringinfo(nside, np.arange(1, 4 * nside))[:2]
    up = n[:, 2] > 0
    b = np.zeros((freq.size, theta.size))
    b[:, up] = beam.power(freq, n[up])
    bbar = np.add.reduceat(b, start, axis=1) / count
    base = np.add.reduceat(sky.t_ref_k - sky.offset_k, start)
    tsum = base[None] * (freq[:, None] / sky.ref_freq_mhz) ** sky.index + sky.offset_k * count
    return (bbar * tsum).sum(1) / (bbar * count).sum(1)


def _interleaved_cpu(fns, repeat):
    """Median process time of each callable, run in turn ``repeat`` times."""
    times = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.process_time()
            fn()
            times[k].append(time.process_time() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def compare_with_baseline(args, over, beam, freq, lat):
    """Section 1: eorinfer against the ring-pixel baseline and the exp floor."""
    print("\n24 h average: eorinfer vs the ring-pixel baseline (CPU-time medians)")
    print("  nside   eorinfer   baseline   exp floor   eor/base   eor/floor   max |rel diff|")
    for nside in args.nside:
        sky = make_sky(load_config(None, over + [f"sky.nside={nside}"]).sky)
        theta = hp.pix2ang(nside, np.arange(12 * nside**2))[0]
        n_up = int(np.sum(equatorial_to_topocentric(np.pi / 2 - theta, 0.0,
                                                    np.radians(lat))[:, 2] > 0))
        x = -np.random.default_rng(0).random((freq.size, n_up))
        diff = np.max(np.abs(drift_average(beam, sky, freq, lat)
                             / ring_pixel_average(beam, sky, freq, lat) - 1))
        t = _interleaved_cpu({"eor": lambda s=sky: drift_average(beam, s, freq, lat),
                              "base": lambda s=sky: ring_pixel_average(beam, s, freq, lat),
                              "exp": lambda v=x: np.exp(v)}, args.repeat)
        print(f"  {nside:5d} {t['eor'] * 1e3:8.1f} ms {t['base'] * 1e3:7.1f} ms "
              f"{t['exp'] * 1e3:8.1f} ms {t['eor'] / t['base']:9.2f} {t['eor'] / t['exp']:10.2f}"
              f"   {diff:.1e}")


def main() -> None:
    """Run both comparisons and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--map", default=str(HASLAM))
    parser.add_argument("--nside", type=int, nargs="+", default=[16, 64, 128])
    args = parser.parse_args()
    over = [f"sky.map={args.map}"] if Path(args.map).is_file() else []
    sky = make_sky(load_config(None, over + ["sky.nside=64"]).sky)
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    freq = np.arange(50.0, 110.5, 1.0)
    lat = 45.0
    print(f"sky: {sky.label}; beam: {beam.label}; {freq.size} channels; nside {sky.nside}")
    compare_with_baseline(args, over, beam, freq, lat)

    t_ring, ring = _timed(lambda: drift_average(beam, sky, freq, lat), args.repeat)
    lst720 = 24.0 * np.arange(720) / 720
    t_brute, brute = _timed(lambda: brute_force_spectrum(beam, sky, freq, lat, lst720), 1)
    diff = np.max(np.abs(ring / brute.mean(axis=0) - 1))
    print("\n24 h average against the brute-force reference (correctness, not a baseline)")
    print(f"  ring reduction (median of {args.repeat}): {t_ring * 1e3:9.1f} ms")
    print(f"  brute force, 720 LSTs:            {t_brute * 1e3:9.1f} ms")
    print(f"  ratio brute / ring:               {t_brute / t_ring:9.1f} x   (target >= 100)")
    print(f"  max relative difference:          {diff:9.2e}")

    t_fft, (lst, fft) = _timed(lambda: drift_lst(beam, sky, freq, lat, 96), args.repeat)
    t_b96, b96 = _timed(lambda: brute_force_spectrum(beam, sky, freq, lat,
                                                     lst_bin_centres(96)), 1)
    diff96 = np.max(np.abs(fft / b96 - 1))
    print("\n96 LST bins")
    print(f"  per-ring FFT (median of {args.repeat}):   {t_fft * 1e3:9.1f} ms")
    print(f"  brute force, 96 LSTs:             {t_b96 * 1e3:9.1f} ms")
    print(f"  ratio brute / FFT:                {t_b96 / t_fft:9.1f} x")
    print(f"  max relative difference:          {diff96:9.2e}")


if __name__ == "__main__":
    main()
