"""NEC LPDA element: first-evaluation time (61 channels) against the cached evaluation, and the
degree-3 / degree-7 log-polynomial residuals of its 24 h Haslam spectrum at 45 deg N.

Run: ``python benchmarks/bench_nec.py [--nside 32]``. Baseline: the same beam read back from the
on-disk cache in the same process (so the ratio is NEC cost / cache cost).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import healpy as hp
import numpy as np

from eorinfer.beam.lpda import LPDABeam, LPDAGeometry
from eorinfer.foreground.logpoly import fit_logpoly
from eorinfer.geometry import hemisphere

HASLAM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "haslam408_nside64.fits"


def lst_averaged_sky(map_gal: np.ndarray, n_topo: np.ndarray, latitude_deg: float,
                     n_ra: int = 256) -> np.ndarray:
    """24 h mean of a Galactic HEALPix map seen at fixed topocentric directions (K)."""
    lat = np.radians(latitude_deg)
    dec = np.arcsin(np.clip(np.sin(lat) * n_topo[:, 2] + np.cos(lat) * n_topo[:, 1], -1, 1))
    ra = np.linspace(0.0, 2 * np.pi, n_ra, endpoint=False)
    th_eq = np.repeat(np.pi / 2 - dec, n_ra)
    ph_eq = np.tile(ra, dec.size)
    th_g, ph_g = hp.Rotator(coord=["C", "G"])(th_eq, ph_eq)
    vals = hp.get_interp_val(map_gal, th_g, ph_g)
    return vals.reshape(dec.size, n_ra).mean(axis=1)


def drift_spectrum(beam_power: np.ndarray, tbar408: np.ndarray, freq: np.ndarray,
                   alpha: float = -2.7, t_cmb: float = 2.725) -> np.ndarray:
    """24 h antenna temperature: sum B T / sum B, with T = (T408 - Tcmb)(nu/408)^alpha + Tcmb."""
    w = beam_power / beam_power.sum(axis=1, keepdims=True)
    return (w @ (tbar408 - t_cmb)) * (freq / 408.0) ** alpha + t_cmb


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--nside", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--design", default=None,
                        help="design.nc: also show the station (designed weights x LPDA)")
    args = parser.parse_args()
    freq = np.arange(50.0, 110.0 + 0.5, 1.0)
    hemi = hemisphere(args.nside)
    geom = LPDAGeometry()
    print(f"geometry: {geom}")
    print(f"dipole lengths (m): {np.round(geom.lengths_m, 4).tolist()}")
    print(f"dipole heights (m): {np.round(geom.heights_m, 4).tolist()}")
    first, cached = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            power = LPDABeam(geom, cache_dir=tmp).power(freq, hemi.n)
            first.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            power2 = LPDABeam(geom, cache_dir=tmp).power(freq, hemi.n)
            cached.append(time.perf_counter() - t0)
            assert np.array_equal(power, power2)
    med_first, med_cached = statistics.median(first), statistics.median(cached)
    print(f"first evaluation, 61 channels, nside {args.nside} ({hemi.n.shape[0]} directions): "
          f"median {med_first:.2f} s over {args.repeats}")
    print(f"cached evaluation (baseline): median {med_cached:.3f} s; ratio NEC/cache = "
          f"{med_first / med_cached:.0f}")
    if HASLAM.is_file():
        tbar = lst_averaged_sky(hp.read_map(HASLAM), hemi.n, 45.0)
        t24 = drift_spectrum(power, tbar, freq)
        flat = drift_spectrum(np.ones_like(power), tbar, freq)
        for deg in (3, 5, 7):
            r = fit_logpoly(freq, t24, deg).rms_k
            r0 = fit_logpoly(freq, flat, deg).rms_k
            print(f"degree {deg}: LPDA residual rms {1e3 * r:.3f} mK; achromatic beam "
                  f"{1e3 * r0:.2e} mK")
        print(f"T_24h(50 MHz) = {t24[0]:.0f} K, T_24h(110 MHz) = {t24[-1]:.0f} K")
        if args.design:
            from eorinfer.beam.station import StationBeam
            from eorinfer.products.design import read_design

            d = read_design(args.design)
            # the beam uses every antenna's weight (pruning removes redundant baselines,
            # which costs noise, not beam)
            station = StationBeam(LPDABeam(geom), d.x_m, d.y_m, d.weights, d.freq_mhz)
            t_arr = drift_spectrum(station.power(freq, hemi.n), tbar, freq)
            for deg in (3, 7):
                print(f"degree {deg}: station ({int(d.kept.sum())} kept antennas, "
                      f"{d.optimizer}) residual rms {1e3 * fit_logpoly(freq, t_arr, deg).rms_k:.3f}"
                      f" mK; element alone {1e3 * fit_logpoly(freq, t24, deg).rms_k:.3f} mK")


if __name__ == "__main__":
    main()
