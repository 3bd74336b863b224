"""Element and station beams on the topocentric hemisphere."""

from eorinfer.beam.base import Beam

__all__ = ["Beam"]
