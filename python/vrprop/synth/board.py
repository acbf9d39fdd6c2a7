"""The ArUco GridBoard that gives the world frame (Debian's OpenCV 4.6 contrib has the pre-4.7 ArUco API; opencv-python the new one).

Board frame (OpenCV, both 4.6 and 4.7+): origin at the top-left corner of marker 0, x along the
columns, y down the rows of the printed board, z into the board. The world frame is the board
frame moved to the board's centre.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from .gl import pyrender


@dataclass(frozen=True)
class BoardSpec:
    dictionary: str = "DICT_4X4_50"
    markers_x: int = 5
    markers_y: int = 7
    marker_length_m: float = 0.04
    marker_separation_m: float = 0.01
    first_marker_id: int = 0
    margin_m: float = 0.02  # white paper around the markers

    @property
    def size_m(self) -> tuple[float, float]:
        """Width (along x) and height (along y) of the marker area."""
        return (self.markers_x * self.marker_length_m + (self.markers_x - 1) * self.marker_separation_m,
                self.markers_y * self.marker_length_m + (self.markers_y - 1) * self.marker_separation_m)

    def world_from_board(self) -> np.ndarray:
        """4x4 T_world_board: the world origin sits at the centre of the marker area."""
        T = np.eye(4)
        T[:2, 3] = [-self.size_m[0] / 2, -self.size_m[1] / 2]
        return T

    def opencv_board(self):
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        ids = np.arange(self.first_marker_id, self.first_marker_id + self.markers_x * self.markers_y)
        return cv2.aruco.GridBoard((self.markers_x, self.markers_y), self.marker_length_m, self.marker_separation_m, d, ids)

    def image(self, px_per_m: float = 2000) -> np.ndarray:
        """The printed board, margin included, as a grey image: 1 px = 1 / px_per_m metres."""
        w, h = (round(s * px_per_m) for s in self.size_m)
        m = round(self.margin_m * px_per_m)
        return self.opencv_board().generateImage((w + 2 * m, h + 2 * m), marginSize=m, borderBits=1)

    def to_dict(self) -> dict:
        return asdict(self)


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
