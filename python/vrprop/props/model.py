"""A prop: a neutral mesh in coloured sections plus blend shapes, V(w) = V_neutral + sum_i w_i B_i."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (float32); +z where a vertex has no face."""
    tri = vertices[faces].astype(np.float64)
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n = np.zeros((len(vertices), 3))
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.maximum(length, 1e-30), np.array([0.0, 0.0, 1.0])).astype(np.float32)


@dataclass
class Section:
    name: str
    color: tuple[float, float, float]  # linear RGB in 0-1, the colour it is painted (and flattened to)


@dataclass
class PropModel:
    name: str
    vertices: np.ndarray          # (V, 3) float32, metres, model frame (origin at the bounding-box centre)
    faces: np.ndarray             # (F, 3) int32, counter-clockwise seen from outside
    vertex_sections: np.ndarray   # (V,) int32 index into sections
    sections: list[Section]
    blend_shape_names: list[str] = field(default_factory=list)
    blend_shapes: np.ndarray | None = None  # (n, V, 3) float32 vertex offsets at weight 1

    def __post_init__(self):
        if self.blend_shapes is None:
            self.blend_shapes = np.zeros((0, len(self.vertices), 3), np.float32)

    @property
    def n_weights(self) -> int:
        return len(self.blend_shape_names)

    def deformed(self, weights) -> np.ndarray:
        """Vertices for blend-shape weights w (each 0-1): V_neutral + sum_i w_i B_i."""
        w = np.asarray(weights, np.float32).reshape(-1)
        if w.shape[0] != self.n_weights:
            raise ValueError(f"prop {self.name} has {self.n_weights} blend shapes, got {w.shape[0]} weights")
        if self.n_weights == 0:
            return self.vertices.copy()
        return self.vertices + np.tensordot(w, self.blend_shapes, axes=1)

    def section_faces(self, s: int) -> np.ndarray:
        """Faces whose vertices belong to section s (every face lies in one section)."""
        return self.faces[self.vertex_sections[self.faces[:, 0]] == s]

    def normals(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """Area-weighted vertex normals of `vertices` (default: the neutral mesh)."""
        return vertex_normals(self.vertices if vertices is None else vertices, self.faces)

    def radius(self) -> float:
        """The largest distance of any vertex from the origin, in any blend-shape extreme (metres)."""
        corners = np.array(np.meshgrid(*[[0.0, 1.0]] * self.n_weights)).reshape(self.n_weights, -1).T \
            if self.n_weights else np.zeros((1, 0))
        return float(max(np.linalg.norm(self.deformed(w), axis=1).max() for w in corners))

    def dimensions(self) -> np.ndarray:
        return self.vertices.max(0) - self.vertices.min(0)
