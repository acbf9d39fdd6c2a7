"""Imports pyrender for headless rendering: OSMesa unless PYOPENGL_PLATFORM says otherwise (egl
works where a GPU driver is present), and numpy 2's missing np.infty that pyrender still uses."""
import ctypes
import os
import sys

import numpy as np

# Mesa (OSMesa) and torch's triton each bring an LLVM; triton loading after Mesa crashes the process
# (torch imports it lazily, e.g. when an optimizer is made). In a process that has torch, load
# triton first; processes that only render never import torch.
if "torch" in sys.modules:
    import torch._dynamo  # noqa: F401

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
if not hasattr(np, "infty"):
    np.infty = np.inf

import OpenGL.contextdata  # noqa: E402
import pyrender  # noqa: E402

# Under OSMesa, getContext() returns a new pointer object each call, equal in hash but not in ==,
# so pyrender's shader cache (keyed by it) never hits and recompiles every program on every draw.
# The context's address is the stable key it needs.
_get_context = OpenGL.contextdata.getContext


def _stable_context(context=None):
    c = _get_context(context)
    try:
        return ctypes.cast(c, ctypes.c_void_p).value
    except (TypeError, ctypes.ArgumentError):
        return c


OpenGL.contextdata.getContext = _stable_context

__all__ = ["pyrender"]
