"""Sky brightness models on the equatorial RING HEALPix grid.

:func:`make_sky` builds a :class:`SkyModel` from a ``[sky]`` configuration section: a
HEALPix FITS map (e.g. Haslam 408 MHz) scaled as a power law, or the built-in analytic
Galactic synchrotron sky (an approximation) when no map is configured.
"""

from eorinfer.sky.factory import make_sky
from eorinfer.sky.io import HealpixMap, read_healpix_map
from eorinfer.sky.model import SkyModel

__all__ = ["SkyModel", "make_sky", "read_healpix_map", "HealpixMap"]
