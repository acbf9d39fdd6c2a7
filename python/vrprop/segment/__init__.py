"""Colour models for segmentation: each section's GMM, fitted from rendered samples (the
per-frame segmentation that uses them is vrprop.track.segment)."""
from .gmm import SectionGMM, fit_section_gmms

__all__ = ["SectionGMM", "fit_section_gmms"]
