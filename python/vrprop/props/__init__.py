"""Props: procedural models of the four paper props, prop bundles (prop.json + mesh.glb), loading."""
from . import catalog
from .bundle import Bundle, BundleError, SectionGMM, load, new_bundle, write
from .model import PropModel, Section

__all__ = ["catalog", "Bundle", "BundleError", "SectionGMM", "load", "new_bundle", "write", "PropModel", "Section"]
