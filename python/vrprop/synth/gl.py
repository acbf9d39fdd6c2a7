"""Imports pyrender for headless rendering: OSMesa unless PYOPENGL_PLATFORM says otherwise (egl
works where a GPU driver is present), and numpy 2's missing np.infty that pyrender still uses."""
import os

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
if not hasattr(np, "infty"):
    np.infty = np.inf

import pyrender  # noqa: E402

__all__ = ["pyrender"]
