"""What real scenes add around a prop: blocks in the props' own colours on the table, and a
skin-toned hand-like occluder gripping the prop. Both are static meshes to the renderer (label 0:
they are never the prop), so they occlude, cast depth and fool a colour segmenter as the real
thing would.
"""
from __future__ import annotations

import numpy as np
import trimesh

from .camera import pose_matrix
from .gl import pyrender

# Where blocks stand: the table around the board, where the sequence's props are held (world metres).
CLUTTER_X_M = (0.08, 0.40)      # |x|: either side of the board's centre
CLUTTER_Y_M = (-0.25, 0.20)
CLUTTER_SIDE_M = (0.025, 0.09)  # block footprint sides: from a cap to a cereal box's width
CLUTTER_HEIGHT_M = (0.01, 0.12)  # the tallest reach the held props' depth
SKIN_LINEAR_RGB = (0.62, 0.36, 0.26)  # a mid skin tone, linear RGB


def _solid(mesh: trimesh.Trimesh, colour) -> pyrender.Mesh:
    material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*colour, 1.0], metallicFactor=0.0,
                                                  roughnessFactor=0.7, doubleSided=True)
    # Faceted (each face its own vertices and normal) and indexed, as the renderer's label pass needs.
    positions = mesh.vertices[mesh.faces].reshape(-1, 3).astype(np.float32)
    normals = np.repeat(mesh.face_normals, 3, axis=0).astype(np.float32)
    indices = np.arange(len(positions), dtype=np.uint32).reshape(-1, 3)
    return pyrender.Mesh([pyrender.Primitive(positions=positions, normals=normals, indices=indices, material=material)])


def clutter_meshes(rng: np.random.Generator, colours: list, n: int) -> list[tuple[pyrender.Mesh, np.ndarray]]:
    """n blocks standing on the table (z = 0 is its top, -z up), each painted one of `colours`
    (linear RGB), with random sizes, places and yaw: (mesh, T_world_block) pairs."""
    out = []
    for _ in range(n):
        sx, sy = rng.uniform(*CLUTTER_SIDE_M, 2)
        h = rng.uniform(*CLUTTER_HEIGHT_M)
        x = rng.choice([-1, 1]) * rng.uniform(*CLUTTER_X_M)
        y = rng.uniform(*CLUTTER_Y_M)
        yaw = rng.uniform(0, np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        colour = colours[int(rng.integers(len(colours)))]
        out.append((_solid(trimesh.creation.box((sx, sy, h)), colour), pose_matrix(R, np.array([x, y, -h / 2]))))
    return out


def hand_mesh() -> pyrender.Mesh:
    """Four fingers side by side: capsules 2 cm thick and 8 cm long, along the mesh's x."""
    fingers = []
    for k in range(4):
        finger = trimesh.creation.capsule(height=0.07 - 0.008 * abs(k - 1.5), radius=0.0095, count=[10, 10])
        finger.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        finger.apply_translation([0.0, (k - 1.5) * 0.019, 0.0])
        fingers.append(finger)
    return _solid(trimesh.util.concatenate(fingers), SKIN_LINEAR_RGB)


def hand_pose(T_world_prop: np.ndarray, radius: float, T_world_camera: np.ndarray, t: float) -> np.ndarray:
    """The fingers across the prop's camera-facing side, off its centre by about half its radius,
    sliding slowly over it: they cover part of the prop (more when the slide brings them nearer its middle)."""
    centre, eye = T_world_prop[:3, 3], T_world_camera[:3, 3]
    toward = (eye - centre) / np.linalg.norm(eye - centre)
    side = np.cross(toward, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    up = np.cross(side, toward)
    slide = 0.75 + 0.25 * np.sin(0.8 * t)
    position = centre + toward * 0.8 * radius + side * slide * radius
    R = np.stack([up, side, toward], 1)  # fingers run along `up`, side by side along `side`
    return pose_matrix(R, position)
