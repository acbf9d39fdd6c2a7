"""mesh.glb: the prop's neutral mesh, one primitive (and material) per section, and its blend
shapes as morph targets named in mesh.extras.targetNames, so engines import a skinned mesh with
blend shapes. Written with pygltflib (trimesh drops morph targets)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib as g

from .model import PropModel, Section, vertex_normals

FLOAT, UINT32 = g.FLOAT, g.UNSIGNED_INT


class _Blob:
    """Accumulates the binary chunk and the accessors that point into it."""

    def __init__(self, gltf: g.GLTF2):
        self.gltf, self.data = gltf, bytearray()

    def add(self, array: np.ndarray, component: int, kind: str, target: int | None, bounds: bool = False) -> int:
        while len(self.data) % 4:
            self.data.append(0)
        raw = np.ascontiguousarray(array).tobytes()
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target))
        self.data += raw
        acc = g.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component, count=len(array), type=kind)
        if bounds:
            acc.min, acc.max = array.min(0).tolist(), array.max(0).tolist()
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def write_glb(model: PropModel, path: Path) -> None:
    gltf = g.GLTF2(asset=g.Asset(generator="vrprop", version="2.0"), scene=0, scenes=[g.Scene(nodes=[0])],
                   nodes=[g.Node(mesh=0, name=model.name)], buffers=[], bufferViews=[], accessors=[], materials=[])
    blob = _Blob(gltf)
    primitives = []
    for s, section in enumerate(model.sections):
        idx = np.flatnonzero(model.vertex_sections == s)
        remap = np.full(len(model.vertices), -1, np.int64)
        remap[idx] = np.arange(len(idx))
        faces = remap[model.section_faces(s)].astype(np.uint32)
        verts = model.vertices[idx].astype(np.float32)
        attrs = g.Attributes(POSITION=blob.add(verts, FLOAT, g.VEC3, g.ARRAY_BUFFER, bounds=True),
                             NORMAL=blob.add(vertex_normals(verts, faces.astype(np.int64)), FLOAT, g.VEC3, g.ARRAY_BUFFER))
        targets = [{"POSITION": blob.add(model.blend_shapes[i][idx].astype(np.float32), FLOAT, g.VEC3, g.ARRAY_BUFFER,
                                         bounds=True)} for i in range(model.n_weights)]
        indices = blob.add(faces.reshape(-1), UINT32, g.SCALAR, g.ELEMENT_ARRAY_BUFFER)
        primitives.append(g.Primitive(attributes=attrs, indices=indices, material=s, targets=targets or None))
        gltf.materials.append(g.Material(name=section.name, pbrMetallicRoughness=g.PbrMetallicRoughness(
            baseColorFactor=[*map(float, section.color), 1.0], metallicFactor=0.0, roughnessFactor=0.6)))
    mesh = g.Mesh(name=model.name, primitives=primitives)
    if model.n_weights:
        mesh.weights = [0.0] * model.n_weights
        mesh.extras = {"targetNames": list(model.blend_shape_names)}
    gltf.meshes = [mesh]
    gltf.buffers = [g.Buffer(byteLength=len(blob.data))]
    gltf.set_binary_blob(bytes(blob.data))
    gltf.save_binary(str(path))


def _read(gltf: g.GLTF2, blob: bytes, accessor: int, where: str) -> np.ndarray:
    a = gltf.accessors[accessor]
    view = gltf.bufferViews[a.bufferView]
    dtype = {FLOAT: np.float32, UINT32: np.uint32, g.UNSIGNED_SHORT: np.uint16}.get(a.componentType)
    width = {g.SCALAR: 1, g.VEC3: 3}.get(a.type)
    if dtype is None or width is None:
        raise ValueError(f"{where}: accessor {accessor} has an unsupported type")
    start = view.byteOffset + (a.byteOffset or 0)
    n = a.count * width
    if start + n * np.dtype(dtype).itemsize > len(blob):
        raise ValueError(f"{where}: accessor {accessor} runs past the binary chunk")
    out = np.frombuffer(blob, dtype=dtype, count=n, offset=start)
    return out.reshape(a.count, width) if width > 1 else out


def read_glb(path: Path, name: str) -> PropModel:
    """Reads a mesh.glb written by write_glb; ValueError naming the file and what is wrong."""
    try:
        gltf = g.GLTF2().load(str(path))
    except Exception as e:
        raise ValueError(f"{path}: not a readable glTF binary ({e})") from e
    blob = gltf.binary_blob()
    if not gltf.meshes or blob is None:
        raise ValueError(f"{path}: no mesh or no binary chunk")
    mesh = gltf.meshes[0]
    target_names = list((mesh.extras or {}).get("targetNames", []))
    vertices, faces, sections, deltas, section_list = [], [], [], [], []
    offset = 0
    for p, prim in enumerate(mesh.primitives):
        where = f"{path}: meshes[0].primitives[{p}]"
        v = _read(gltf, blob, prim.attributes.POSITION, where)
        f = _read(gltf, blob, prim.indices, where).reshape(-1, 3).astype(np.int64)
        if f.size and f.max() >= len(v):
            raise ValueError(f"{where}: an index points past the vertices")
        targets = prim.targets or []
        if len(targets) != len(target_names):
            raise ValueError(f"{where}: {len(targets)} morph targets, extras.targetNames has {len(target_names)}")
        deltas.append([_read(gltf, blob, t["POSITION"], where) for t in targets])
        mat = gltf.materials[prim.material] if prim.material is not None else None
        color = tuple(mat.pbrMetallicRoughness.baseColorFactor[:3]) if mat else (1.0, 1.0, 1.0)
        section_list.append(Section(mat.name if mat and mat.name else f"section{p}", color))
        vertices.append(v)
        faces.append(f + offset)
        sections.append(np.full(len(v), p, np.int32))
        offset += len(v)
    blend = (np.stack([np.concatenate([d[i] for d in deltas]) for i in range(len(target_names))])
             if target_names else None)
    return PropModel(name, np.concatenate(vertices).astype(np.float32), np.concatenate(faces).astype(np.int32),
                     np.concatenate(sections), section_list, target_names, blend)
