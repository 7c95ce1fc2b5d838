"""C99 export of piezoid's controllers and inverse-hysteresis feedforward (a library)."""

from piezoid.export.cgen import CExport, Source, export_c
from piezoid.export.reference import ExportedLaw

__all__ = ["CExport", "ExportedLaw", "Source", "export_c"]
