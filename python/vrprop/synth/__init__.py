"""Synthetic RGB-D data: training samples (paper §3.1) and egocentric sequences."""
from .camera import Intrinsics
from .samples import Sample, SampleConfig, SampleGenerator

__all__ = ["Intrinsics", "Sample", "SampleConfig", "SampleGenerator"]
