"""The rotation into equatorial coordinates in blocks: equal to healpy's, and interruptible."""

from __future__ import annotations

import signal
import time

import healpy as hp
import numpy as np
import pytest

from eorinfer.sky import rotate
from eorinfer.sky.rotate import rotate_pixels, to_equatorial


@pytest.mark.parametrize("chunk", [100, 3072, 1 << 17])
def test_blocks_equal_healpy_rotate_map_pixel_bitwise(chunk, monkeypatch):
    monkeypatch.setattr(rotate, "CHUNK_PIXELS", chunk)
    rng = np.random.default_rng(3)
    maps = rng.standard_normal((2, hp.nside2npix(16)))
    rot = hp.Rotator(coord=["G", "C"])
    want = np.stack([rot.rotate_map_pixel(m) for m in maps])
    assert np.array_equal(rotate_pixels(rot, maps), want)
    assert np.array_equal(to_equatorial(maps[0], "galactic"), want[0])


class _Stop(Exception):
    pass


def test_a_signal_stops_a_large_rotation_within_half_a_second():
    """nside 512 takes seconds in one healpy call; in blocks the handler runs within ~0.1 s."""
    maps = np.random.default_rng(4).standard_normal((1, hp.nside2npix(512)))
    fired = {}

    def handler(signum, frame):
        fired["t"] = time.perf_counter()
        raise _Stop

    old = signal.signal(signal.SIGALRM, handler)
    try:
        due = time.perf_counter() + 0.2
        signal.setitimer(signal.ITIMER_REAL, 0.2)
        with pytest.raises(_Stop):
            rotate_pixels(hp.Rotator(coord=["G", "C"]), maps)
        assert fired["t"] - due < 0.5  # the handler ran within 0.5 s of the signal
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
