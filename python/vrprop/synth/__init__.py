"""Synthetic RGB-D data: training samples (paper §3.1) and egocentric sequences.

The renderer's classes load on first use: importing them pulls in Mesa's OpenGL (and its LLVM), which
must stay out of processes that train with torch (see dataset.py)."""
from .camera import Intrinsics

_LAZY = {"Sample": "samples", "SampleConfig": "samples", "SampleGenerator": "samples", "CropSampler": "samples"}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)


__all__ = ["Intrinsics", *_LAZY]
