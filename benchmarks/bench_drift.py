"""Benchmark: drift-scan reductions against the brute-force LST loop, in one process.

Run: ``python benchmarks/bench_drift.py [--repeat N] [--map PATH]``

1. 24 h average, 61 channels (50-110 MHz), nside 64, chromatic Gaussian beam, 45 N:
   ring reduction vs a brute-force loop over 720 LSTs. Prints both times (median of
   ``--repeat`` runs of the fast method; the brute force runs once), the ratio and the
   maximum relative difference.
2. 96 LST bins by the per-ring FFT vs the brute-force loop at the same 96 LSTs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from eorinfer.beam.analytic import GaussianBeam
from eorinfer.config import load_config
from eorinfer.drift import brute_force_spectrum, drift_average, drift_lst, lst_bin_centres
from eorinfer.sky import make_sky

HASLAM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "haslam408_nside64.fits"


def _timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    """Run both comparisons and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--map", default=str(HASLAM))
    args = parser.parse_args()
    over = [f"sky.map={args.map}"] if Path(args.map).is_file() else []
    sky = make_sky(load_config(None, over + ["sky.nside=64"]).sky)
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    freq = np.arange(50.0, 110.5, 1.0)
    lat = 45.0
    print(f"sky: {sky.label}; beam: {beam.label}; {freq.size} channels; nside {sky.nside}")

    t_ring, ring = _timed(lambda: drift_average(beam, sky, freq, lat), args.repeat)
    lst720 = 24.0 * np.arange(720) / 720
    t_brute, brute = _timed(lambda: brute_force_spectrum(beam, sky, freq, lat, lst720), 1)
    diff = np.max(np.abs(ring / brute.mean(axis=0) - 1))
    print("\n24 h average")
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
