"""Offscreen rendering of props (and, for sequences, a textured table and board) with pyrender.

Frames follow OpenCV: the camera pose is T_world_camera with x right, y down, z forward; object
poses are T_world_object. The renderer returns lit colour, metric depth and a label image (per
prop and section), from which masks and ground truth follow.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..props.model import PropModel
from .camera import CV_TO_GL, Intrinsics
from .gl import pyrender

LABELS_PER_PROP = 16  # label = 1 + prop_index * 16 + section (uint8: up to 15 props of 16 sections)


@dataclass
class PropInstance:
    model: PropModel
    pose: np.ndarray                   # 4x4 T_world_object
    weights: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))


@dataclass
class Lighting:
    ambient: float = 0.35
    key_intensity: float = 3.0
    key_direction: np.ndarray = field(default_factory=lambda: np.array([0.3, 0.4, 1.0]))  # travel dir., camera frame
    tint: np.ndarray = field(default_factory=lambda: np.ones(3))

    @staticmethod
    def random(rng: np.random.Generator) -> "Lighting":
        d = rng.normal(size=3)
        d[2] = abs(d[2]) + 0.3  # light travels away from the camera side, so props are lit
        return Lighting(float(rng.uniform(0.15, 0.6)), float(rng.uniform(1.0, 6.0)), d / np.linalg.norm(d),
                        rng.uniform(0.85, 1.15, 3))


@dataclass
class Rendered:
    color: np.ndarray   # (H, W, 3) uint8, black where nothing was drawn
    depth: np.ndarray   # (H, W) float32 metres, 0 where nothing was drawn
    labels: np.ndarray  # (H, W) uint8, 0 = no prop, else 1 + prop * 16 + section (visible pixels only)


class Renderer:
    def __init__(self, intrinsics: Intrinsics = Intrinsics(), znear: float = 0.05, zfar: float = 20.0):
        self.intrinsics = intrinsics
        self._gl = pyrender.OffscreenRenderer(intrinsics.width, intrinsics.height)
        # A rigid prop's meshes never change: kept, they stay uploaded to the GL context between
        # renders (PyOpenGL's per-call overhead made re-uploading the biggest cost of a small render).
        self._rigid_meshes: dict[int, list[tuple[pyrender.Mesh, pyrender.Mesh]]] = {}
        # +0.5: pyrender's pixel centres are offset from OpenCV's by half a pixel.
        self._camera = pyrender.IntrinsicsCamera(intrinsics.fx, intrinsics.fy, intrinsics.cx + 0.5, intrinsics.cy + 0.5,
                                                 znear=znear, zfar=zfar)

    def close(self) -> None:
        self._gl.delete()

    def _section_meshes(self, p: PropInstance) -> list[tuple[pyrender.Mesh, pyrender.Mesh]]:
        """Per section: the mesh, and its twin with reversed winding for the label pass."""
        if p.model.n_weights == 0:
            key = id(p.model)
            if key not in self._rigid_meshes:
                self._rigid_meshes[key] = self._build_section_meshes(p)
            return self._rigid_meshes[key]
        return self._build_section_meshes(p)

    @staticmethod
    def _build_section_meshes(p: PropInstance) -> list[tuple[pyrender.Mesh, pyrender.Mesh]]:
        verts = p.model.deformed(p.weights) if p.model.n_weights else p.model.vertices
        normals = p.model.normals(verts)
        meshes = []
        for s, section in enumerate(p.model.sections):
            faces = p.model.section_faces(s)
            material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*section.color, 1.0], metallicFactor=0.0,
                                                          roughnessFactor=0.6, doubleSided=True)
            prim = pyrender.Primitive(positions=verts, normals=normals, indices=faces, material=material)
            twin = pyrender.Primitive(positions=verts, indices=faces[:, ::-1].copy(), material=material)
            meshes.append((pyrender.Mesh([prim]), pyrender.Mesh([twin])))
        return meshes

    @staticmethod
    def _reversed(mesh: pyrender.Mesh) -> pyrender.Mesh:
        return pyrender.Mesh([pyrender.Primitive(positions=p.positions, indices=p.indices[:, ::-1].copy(),
                                                 material=p.material) for p in mesh.primitives])

    def camera(self, intrinsics: Intrinsics) -> pyrender.IntrinsicsCamera:
        """A camera of other intrinsics but this renderer's image size (e.g. a crop's)."""
        assert (intrinsics.width, intrinsics.height) == (self.intrinsics.width, self.intrinsics.height)
        return pyrender.IntrinsicsCamera(intrinsics.fx, intrinsics.fy, intrinsics.cx + 0.5, intrinsics.cy + 0.5,
                                         znear=self._camera.znear, zfar=self._camera.zfar)

    def render(self, props: list[PropInstance], camera_pose: np.ndarray | None = None, lighting: Lighting | None = None,
               static: list[tuple[pyrender.Mesh, np.ndarray]] = (), with_labels: bool = True,
               camera: pyrender.IntrinsicsCamera | None = None, labels_only: bool = False) -> Rendered:
        """Colour, depth and labels of `props` (and `static` meshes) seen from `camera_pose`.
        `labels_only` skips the colour pass (colour and depth come back empty)."""
        lighting = lighting or Lighting()
        T_wc = np.eye(4) if camera_pose is None else camera_pose
        scene = pyrender.Scene(bg_color=[0, 0, 0, 0], ambient_light=[lighting.ambient] * 3)
        scene.add(camera or self._camera, pose=T_wc @ CV_TO_GL)
        # Key light: a directional light travelling along key_direction (camera frame).
        d = T_wc[:3, :3] @ lighting.key_direction
        z = -d / np.linalg.norm(d)  # pyrender lights shine along their -z
        x = np.cross([0.0, 1.0, 0.3], z)
        x /= np.linalg.norm(x)
        light_pose = np.eye(4)
        light_pose[:3, :3] = np.stack([x, np.cross(z, x), z], 1)
        scene.add(pyrender.DirectionalLight(color=np.clip(lighting.tint, 0, 2), intensity=lighting.key_intensity),
                  pose=light_pose)
        seg_map = {}
        for k, (mesh, pose) in enumerate(static):   # names: a deterministic draw order (gl.py)
            seg_map[scene.add(mesh, name=f"static {k}", pose=pose)] = [0, 0, 0]  # occludes props in the label pass
        twins = []
        for i, p in enumerate(props):
            label = 1 + i * LABELS_PER_PROP
            for s, (mesh, twin) in enumerate(self._section_meshes(p)):
                seg_map[scene.add(mesh, name=f"prop {i} section {s}", pose=p.pose)] = [label + s] * 3
                twins.append((twin, p.pose, label + s))
        h, w = self.intrinsics.height, self.intrinsics.width
        if labels_only:
            color, depth = np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32)
        else:
            color, depth = self._gl.render(scene)
        labels = np.zeros(depth.shape, np.uint8)
        if (with_labels or labels_only) and props:
            # pyrender's label (SEG) pass culls back faces, which the double-sided colour pass draws:
            # the reversed twins make it draw every face too, so labels cover exactly what was drawn.
            for twin, pose, label in twins:
                seg_map[scene.add(twin, name=f"twin {label}", pose=pose)] = [label] * 3
            for k, (mesh, pose) in enumerate(static):
                seg_map[scene.add(self._reversed(mesh), name=f"static {k} reversed", pose=pose)] = [0, 0, 0]
            seg, _ = self._gl.render(scene, flags=pyrender.RenderFlags.SEG, seg_node_map=seg_map)
            labels = seg[..., 0].astype(np.uint8)
        return Rendered(np.ascontiguousarray(color[..., :3]), depth.astype(np.float32), labels)
