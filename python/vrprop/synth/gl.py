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


def _sorted_mesh_nodes(self, scene):
    """pyrender's draw order (opaque then transparent, each far to near by node position) with ties
    broken by node name. A prop's sections share one pose, so they were drawn in the order of a
    set, which changes from scene to scene: where two sections meet at one depth (a cup's rim) a
    pixel's colour changed between two renders of the same frame."""
    cam_loc = scene.get_pose(scene.main_camera_node)[:3, 3]

    def order(n):
        return -float(np.linalg.norm(scene.get_pose(n)[:3, 3] - cam_loc)), n.name or ""
    nodes = sorted(scene.mesh_nodes, key=order)
    return [n for n in nodes if not n.mesh.is_transparent] + [n for n in nodes if n.mesh.is_transparent]


pyrender.Renderer._sorted_mesh_nodes = _sorted_mesh_nodes

__all__ = ["pyrender"]
