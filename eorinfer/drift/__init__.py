"""Drift-scan observation of a sky by a beam fixed to the ground.

- :func:`drift_average`: exact 24 h average by the declination-ring reduction;
- :func:`drift_lst`: LST-resolved spectra by a per-ring FFT correlation;
- :func:`brute_force_spectrum` / :func:`brute_force_average`: the direct LST loop of
  Eq. T_sta, the reference both are tested against.
"""

from eorinfer.drift.average import drift_average, ring_mean_beam
from eorinfer.drift.brute import brute_force_average, brute_force_spectrum
from eorinfer.drift.lst import drift_lst, lst_bin_centres
from eorinfer.drift.rings import Rings, rings

__all__ = ["drift_average", "drift_lst", "brute_force_spectrum", "brute_force_average",
           "ring_mean_beam", "lst_bin_centres", "Rings", "rings"]
