"""Physical global 21 cm model after Mirocha / ARES (SIGNAL_MODEL.md sections 1-7).

Public names: :class:`PhysicalModel`, :class:`PhysicalHistory`, the conventions
(:data:`ARES`, :data:`CONSISTENT`, :func:`get_convention`) and the source model.
"""

from eorinfer.signal.physical.conventions import ARES, CONSISTENT, Convention, get_convention
from eorinfer.signal.physical.model import PhysicalHistory, PhysicalModel
from eorinfer.signal.physical.sources import SourceModel, xray_band_factor

__all__ = ["ARES", "CONSISTENT", "Convention", "PhysicalHistory", "PhysicalModel",
           "SourceModel", "get_convention", "xray_band_factor"]
