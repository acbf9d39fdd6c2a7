"""Segmentation reference: the crop now; per-section GMM colour classification comes with training."""
from .crop import crop_box, crop_square

__all__ = ["crop_box", "crop_square"]
