using System;
using System.Collections.Generic;
using System.IO;
using System.Text;

namespace VRProp.Bundles
{
    /// <summary>
    /// The part of glTF 2.0 binary (.glb) our bundles use: one mesh, one primitive per section with
    /// POSITION, uint32/uint16 indices and POSITION morph targets named in mesh.extras.targetNames.
    /// Not a general glTF reader; everything it cannot read is named.
    /// </summary>
    internal static class GlbReader
    {
        private const uint Magic = 0x46546C67;      // "glTF"
        private const uint JsonChunk = 0x4E4F534A;  // "JSON"
        private const uint BinChunk = 0x004E4942;   // "BIN\0"
        private const int HeaderBytes = 12, ChunkHeaderBytes = 8;
        private const int Float = 5126, UnsignedInt = 5125, UnsignedShort = 5123;

        internal static BlendShapeMesh Read(string path)
        {
            byte[] file;
            try { file = File.ReadAllBytes(path); }
            catch (Exception e) when (e is IOException || e is UnauthorizedAccessException)
            {
                throw new PropBundleException(path, "cannot be read (" + e.Message + ")", e);
            }
            return new Glb(path, file).Mesh();
        }

        private sealed class Glb
        {
            private readonly string path;
            private readonly byte[] file;
            private readonly JsonFields f;
            private readonly Dictionary<string, object> gltf;
            private readonly int binStart, binLength;

            public Glb(string path, byte[] file)
            {
                this.path = path;
                this.file = file;
                f = new JsonFields(path, (at, why) => new PropBundleException(at, why));
                if (file.Length < HeaderBytes + ChunkHeaderBytes || BitConverter.ToUInt32(file, 0) != Magic)
                    Fail("not a glTF binary (no 'glTF' header)");
                if (BitConverter.ToUInt32(file, 4) != 2) Fail("glTF binary version " + BitConverter.ToUInt32(file, 4) + ", expected 2");
                long jsonLength = BitConverter.ToUInt32(file, HeaderBytes);
                if (BitConverter.ToUInt32(file, HeaderBytes + 4) != JsonChunk || HeaderBytes + ChunkHeaderBytes + jsonLength > file.Length)
                    Fail("the first chunk is not a whole JSON chunk");
                try
                {
                    string json = Encoding.UTF8.GetString(file, HeaderBytes + ChunkHeaderBytes, (int)jsonLength).TrimEnd(' ', '\0');
                    gltf = MiniJson.Parse(json) as Dictionary<string, object>;
                }
                catch (FormatException e) { Fail("its JSON chunk is not valid JSON: " + e.Message); }
                if (gltf == null) Fail("its JSON chunk is not an object");
                long bin = HeaderBytes + ChunkHeaderBytes + jsonLength;
                if (bin + ChunkHeaderBytes > file.Length || BitConverter.ToUInt32(file, (int)bin + 4) != BinChunk) Fail("no binary chunk");
                long length = BitConverter.ToUInt32(file, (int)bin);
                if (bin + ChunkHeaderBytes + length > file.Length) Fail("the binary chunk runs past the end of the file");
                binStart = (int)bin + ChunkHeaderBytes;
                binLength = (int)length;
            }

            private void Fail(string why) { throw new PropBundleException(path, why); }

            public BlendShapeMesh Mesh()
            {
                Dictionary<string, object> mesh = f.At(f.List(gltf, "meshes"), 0, "meshes");
                string[] targetNames = TargetNames(mesh);
                List<object> primitives = f.List(mesh, "primitives", "meshes[0]");
                List<object> materials = f.OptionalList(gltf, "materials");
                var positions = new List<float>();
                var triangles = new List<int>();
                var sections = new List<int>();
                var deltas = new List<float>[targetNames.Length];
                for (int t = 0; t < deltas.Length; t++) deltas[t] = new List<float>();
                var sectionNames = new string[primitives.Count];
                for (int p = 0; p < primitives.Count; p++)
                {
                    string where = "meshes[0].primitives[" + p + "]";
                    Dictionary<string, object> prim = f.At(primitives, p, "meshes[0].primitives");
                    float[] v = Floats(f.Int(f.Obj(prim, "attributes", where), "POSITION", where + ".attributes"), where);
                    int vertexCount = v.Length / 3, offset = positions.Count / 3;
                    foreach (int i in Indices(f.Int(prim, "indices", where), where))
                    {
                        if (i >= vertexCount) Fail(where + ": an index points past the vertices");
                        triangles.Add(i + offset);
                    }
                    List<object> targets = f.OptionalList(prim, "targets", where);
                    if (targets.Count != targetNames.Length)
                        Fail(where + ": " + targets.Count + " morph targets, extras.targetNames has " + targetNames.Length);
                    for (int t = 0; t < targets.Count; t++)
                    {
                        string target = where + ".targets[" + t + "]";
                        float[] d = Floats(f.Int(f.At(targets, t, where + ".targets"), "POSITION", target), target);
                        if (d.Length != v.Length) Fail(target + ": " + d.Length / 3 + " deltas for " + vertexCount + " vertices");
                        deltas[t].AddRange(d);
                    }
                    positions.AddRange(v);
                    for (int k = 0; k < vertexCount; k++) sections.Add(p);
                    sectionNames[p] = MaterialName(prim, materials, p, where);
                }
                if (triangles.Count % 3 != 0) Fail("index count is not a multiple of 3");
                var deltaArrays = new float[targetNames.Length][];
                for (int t = 0; t < deltas.Length; t++) deltaArrays[t] = deltas[t].ToArray();
                float[] all = positions.ToArray();
                CheckFinite(all, "vertices");
                foreach (float[] d in deltaArrays) CheckFinite(d, "morph targets");
                return new BlendShapeMesh(all, deltaArrays, triangles.ToArray(), sections.ToArray(), targetNames, sectionNames);
            }

            private void CheckFinite(float[] values, string what)
            {
                foreach (float x in values) if (float.IsNaN(x) || float.IsInfinity(x)) Fail(what + " contain NaN or infinity");
            }

            private string[] TargetNames(Dictionary<string, object> mesh)
            {
                if (!f.Has(mesh, "extras")) return new string[0];
                Dictionary<string, object> extras = f.Obj(mesh, "extras", "meshes[0]");
                List<object> list = f.OptionalList(extras, "targetNames", "meshes[0].extras");
                var result = new string[list.Count];
                for (int i = 0; i < list.Count; i++)
                {
                    result[i] = list[i] as string;
                    if (result[i] == null) Fail("meshes[0].extras.targetNames[" + i + "] must be a string");
                }
                return result;
            }

            private string MaterialName(Dictionary<string, object> prim, List<object> materials, int p, string where)
            {
                if (!f.Has(prim, "material")) return "section" + p;
                Dictionary<string, object> material = f.At(materials, f.Int(prim, "material", where), "materials");
                string name = f.OptionalStr(material, "name", "materials");
                return string.IsNullOrEmpty(name) ? "section" + p : name;
            }

            // Where one accessor's elements lie in the file, checked to lie inside the binary chunk.
            private struct Span
            {
                public int ComponentType, Width, Count, Start, Stride;
            }

            private Span Accessor(int index, string where)
            {
                string at = where + ": accessor " + index;
                Dictionary<string, object> a = f.At(f.List(gltf, "accessors"), index, "accessors");
                string type = f.Str(a, "type", at);
                var s = new Span { ComponentType = f.Int(a, "componentType", at), Count = f.Int(a, "count", at),
                                   Width = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : 0 };
                if (s.Width == 0) Fail(at + " has type " + type + ", expected SCALAR or VEC3");
                Dictionary<string, object> view = f.At(f.List(gltf, "bufferViews"), f.Int(a, "bufferView", at), "bufferViews");
                long start = (long)f.OptionalInt(view, "byteOffset", 0, "bufferViews") + f.OptionalInt(a, "byteOffset", 0, at);
                int size = s.ComponentType == UnsignedShort ? 2 : 4;
                s.Stride = f.OptionalInt(view, "byteStride", 0, "bufferViews");
                if (s.Stride == 0) s.Stride = size * s.Width;
                long end = start + (long)s.Stride * Math.Max(0, s.Count - 1) + (long)size * s.Width;
                if (s.Count < 0 || start < 0 || s.Stride < size * s.Width || s.Count > 0 && end > binLength) Fail(at + " runs past the binary chunk");
                s.Start = binStart + (int)start;
                return s;
            }

            private float[] Floats(int accessor, string where)
            {
                Span s = Accessor(accessor, where);
                if (s.ComponentType != Float || s.Width != 3) Fail(where + ": accessor " + accessor + " must be float VEC3");
                var result = new float[s.Count * 3];
                for (int i = 0; i < s.Count; i++)
                    for (int c = 0; c < 3; c++) result[i * 3 + c] = BitConverter.ToSingle(file, s.Start + i * s.Stride + 4 * c);
                return result;
            }

            private int[] Indices(int accessor, string where)
            {
                Span s = Accessor(accessor, where);
                if (s.Width != 1 || s.ComponentType != UnsignedInt && s.ComponentType != UnsignedShort)
                    Fail(where + ": indices must be uint32 or uint16 scalars");
                var result = new int[s.Count];
                for (int i = 0; i < s.Count; i++)
                {
                    long v = s.ComponentType == UnsignedInt ? BitConverter.ToUInt32(file, s.Start + i * s.Stride)
                                                            : BitConverter.ToUInt16(file, s.Start + i * s.Stride);
                    if (v > int.MaxValue) Fail(where + ": index " + v + " out of range");
                    result[i] = (int)v;
                }
                return result;
            }
        }
    }
}
