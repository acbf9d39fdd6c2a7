"""The ArUco GridBoard and the table, as the renderer draws them. The board's spec and frames are
the localisation stage's (`track/localisation.py`), so what is drawn is what the tracker reads."""
from __future__ import annotations

import cv2
import numpy as np

from ..track.localisation import BoardSpec  # noqa: F401  (the board spec lives with the stage that reads it)
from .gl import pyrender


def _textured_quad(corners: np.ndarray, image_rgb: np.ndarray) -> pyrender.Mesh:
    """A quad with `image_rgb` stretched over it; corners: top-left, top-right, bottom-right,
    bottom-left of the image, in the mesh's frame."""
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # glTF/pyrender: v up from the image bottom
    texture = pyrender.Texture(source=image_rgb, source_channels="RGB",
                               sampler=pyrender.Sampler(magFilter=0x2601, minFilter=0x2703))
    material = pyrender.MetallicRoughnessMaterial(baseColorTexture=texture, metallicFactor=0.0, roughnessFactor=0.9,
                                                  doubleSided=True)
    prim = pyrender.Primitive(positions=corners.astype(np.float32), texcoord_0=uv,
                              normals=np.tile([0, 0, -1.0], (4, 1)).astype(np.float32),
                              indices=np.array([[0, 2, 1], [0, 3, 2]]), material=material)
    return pyrender.Mesh([prim])


def board_mesh(spec: BoardSpec) -> pyrender.Mesh:
    """The printed board lying in the world plane z = 0 (its normal, -z, faces up off the table)."""
    w, h = spec.size_m
    m = spec.margin_m
    corners = np.array([[-w / 2 - m, -h / 2 - m, 0], [w / 2 + m, -h / 2 - m, 0], [w / 2 + m, h / 2 + m, 0],
                        [-w / 2 - m, h / 2 + m, 0]])
    return _textured_quad(corners, cv2.cvtColor(spec.image(), cv2.COLOR_GRAY2RGB))


def table_mesh(rng: np.random.Generator, size=(1.4, 1.0)) -> pyrender.Mesh:
    """A wooden-looking table top 1 mm below the board (world z = +0.001, z points down)."""
    hgt, wid = 512, 720
    grain = cv2.resize(rng.random((8, 256), dtype=np.float32), (wid, hgt), interpolation=cv2.INTER_CUBIC)
    rings = np.sin(np.linspace(0, 60, wid)[None, :] + 6 * grain) * 0.5 + 0.5
    base = np.array([150, 100, 60], np.float32) * rng.uniform(0.7, 1.2)
    img = np.clip(base[None, None] * (0.75 + 0.35 * rings[..., None]), 0, 255).astype(np.uint8)
    w, h = size
    corners = np.array([[-w / 2, -h / 2, 0.001], [w / 2, -h / 2, 0.001], [w / 2, h / 2, 0.001], [-w / 2, h / 2, 0.001]])
    return _textured_quad(corners, img)
