"""eorinfer: global 21 cm signal detection with a dense digital-beamforming array.

Importing the package only exposes names; it has no side effects.
"""

from eorinfer._version import __version__

__all__ = ["__version__"]
