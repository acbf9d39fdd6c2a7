"""Segmentation reference (paper §3.2): per-section GMM colour classification, flattening, ROIs, and the crop."""
from .crop import CropRule, crop_box, crop_intrinsics, crop_square, silhouette_spread
from .gmm import SectionGMM, fit_section_gmms
from .segmenter import BACKGROUND, Segmentation, Segmenter, classify, flatten, mahalanobis_lut

__all__ = ["CropRule", "silhouette_spread", "crop_box", "crop_intrinsics", "crop_square", "SectionGMM", "fit_section_gmms",
           "BACKGROUND", "Segmentation", "Segmenter", "classify", "flatten", "mahalanobis_lut"]
