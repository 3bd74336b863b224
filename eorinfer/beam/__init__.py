"""Element and station beams on the topocentric hemisphere.

- :mod:`eorinfer.beam.analytic`: isotropic, Gaussian, dipoles over a ground plane;
- :mod:`eorinfer.beam.cube`: user-supplied HEALPix FITS beam cubes;
- :mod:`eorinfer.beam.station`: P = |g|^2 |G_a|^2 of a weighted array;
- :mod:`eorinfer.beam.lpda`: the NEC-modelled log-periodic element;
- :func:`build_beam`: the beam of a ``[beam]`` section (and a design, for a station).
"""

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam, IsotropicBeam
from eorinfer.beam.base import Beam
from eorinfer.beam.factory import build_beam, make_element
from eorinfer.beam.station import StationBeam

__all__ = ["Beam", "GaussianBeam", "DipoleBeam", "IsotropicBeam", "StationBeam", "build_beam",
           "make_element"]
