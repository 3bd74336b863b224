"""Element and station beams on the topocentric hemisphere.

- :mod:`eorinfer.beam.analytic`: isotropic, Gaussian, dipoles over a ground plane;
- :mod:`eorinfer.beam.cube`: user-supplied HEALPix FITS beam cubes;
- :mod:`eorinfer.beam.station`: P = |g|^2 |G_a|^2 of a weighted array;
- :mod:`eorinfer.beam.lpda`: the NEC-modelled log-periodic element;
- :func:`make_beam`: the beam of a configuration.
"""

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam, IsotropicBeam
from eorinfer.beam.base import Beam
from eorinfer.beam.factory import make_beam, make_element
from eorinfer.beam.station import StationBeam

__all__ = ["Beam", "GaussianBeam", "DipoleBeam", "IsotropicBeam", "StationBeam", "make_beam",
           "make_element"]
