"""Segmentation reference (paper §3.2): per-section GMM colour classification, flattening, ROIs, and the crop."""
from .crop import crop_box, crop_intrinsics, crop_square
from .gmm import fit_section_gmms
from .segmenter import BACKGROUND, Segmentation, Segmenter, classify, flatten, mahalanobis_lut

__all__ = ["crop_box", "crop_intrinsics", "crop_square", "fit_section_gmms", "BACKGROUND", "Segmentation", "Segmenter", "classify",
           "flatten", "mahalanobis_lut"]
