"""Building blocks for procedural props: parametric surface patches with one section each.

A patch is a grid of vertices from f(u, v) -> xyz; each patch belongs to one coloured section, so
every vertex has exactly one section (vertices on a section border are duplicated, which keeps
colours crisp and blend shapes crack-free as long as deformations are functions of position).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

Surface = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (u, v) grids -> (..., 3) points


@dataclass
class MeshBuilder:
    vertices: list[np.ndarray] = field(default_factory=list)
    faces: list[np.ndarray] = field(default_factory=list)
    sections: list[np.ndarray] = field(default_factory=list)
    _count: int = 0

    def patch(self, surface: Surface, nu: int, nv: int, section: int, flip: bool = False,
              u_range=(0.0, 1.0), v_range=(0.0, 1.0)) -> None:
        """Adds a (nu+1) x (nv+1) grid patch; `flip` reverses the winding (outward normals)."""
        u, v = np.meshgrid(np.linspace(*u_range, nu + 1), np.linspace(*v_range, nv + 1), indexing="ij")
        pts = surface(u, v).reshape(-1, 3)
        idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1) + self._count
        a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
        tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
        if flip:
            tris = tris[:, ::-1]
        # Degenerate triangles (a patch collapsing to a point, as a disc's centre) are dropped.
        p = np.concatenate(self.vertices + [pts]) if self.vertices else pts
        area = np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
        self.vertices.append(pts)
        self.faces.append(tris[area > 1e-12])
        self.sections.append(np.full(len(pts), section, dtype=np.int32))
        self._count += len(pts)

    def box(self, size, center=(0, 0, 0), sections=(0, 0, 0, 0, 0, 0), n=(1, 1, 1), bands=None) -> None:
        """An axis-aligned box of `size`; sections per face in the order +x, -x, +y, -y, +z, -z.
        `bands` {face: (fraction, section)} paints the first `fraction` of a face along its first
        edge direction (x for the +-z faces, y for the +-x faces) in another section."""
        sx, sy, sz = np.asarray(size, float) / 2
        cx, cy, cz = center
        nx, ny, nz = n
        bands = bands or {}

        def plane(origin, du, dv):
            o, du, dv = map(np.asarray, (origin, du, dv))
            return lambda u, v: o + u[..., None] * du + v[..., None] * dv

        def face(k, surface, nu, nv, flip=False):
            if k not in bands:
                return self.patch(surface, nu, nv, sections[k], flip=flip)
            fraction, section = bands[k]
            nu_band = max(1, round(nu * fraction))
            self.patch(surface, nu_band, nv, section, flip=flip, u_range=(0.0, fraction))
            self.patch(surface, max(1, nu - nu_band), nv, sections[k], flip=flip, u_range=(fraction, 1.0))

        face(0, plane((cx + sx, cy - sy, cz - sz), (0, 2 * sy, 0), (0, 0, 2 * sz)), ny, nz)
        face(1, plane((cx - sx, cy - sy, cz - sz), (0, 2 * sy, 0), (0, 0, 2 * sz)), ny, nz, flip=True)
        face(2, plane((cx - sx, cy + sy, cz - sz), (2 * sx, 0, 0), (0, 0, 2 * sz)), nx, nz, flip=True)
        face(3, plane((cx - sx, cy - sy, cz - sz), (2 * sx, 0, 0), (0, 0, 2 * sz)), nx, nz)
        face(4, plane((cx - sx, cy - sy, cz + sz), (2 * sx, 0, 0), (0, 2 * sy, 0)), nx, ny)
        face(5, plane((cx - sx, cy - sy, cz - sz), (2 * sx, 0, 0), (0, 2 * sy, 0)), nx, ny, flip=True)

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices float32 (V,3), faces int32 (F,3), vertex sections int32 (V,)), vertices and faces
        sorted by section: the order a glTF file with one primitive per section stores them in."""
        v, f, s = np.concatenate(self.vertices), np.concatenate(self.faces), np.concatenate(self.sections)
        order = np.argsort(s, kind="stable")
        new_index = np.empty_like(order)
        new_index[order] = np.arange(len(order))
        faces = new_index[f]
        faces = faces[np.argsort(s[order][faces[:, 0]], kind="stable")]
        return v[order].astype(np.float32), faces.astype(np.int32), s[order]
