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
            var glb = new Glb(path, file);
            return glb.Mesh();
        }

        private sealed class Glb
        {
            private readonly string path;
            private readonly byte[] file;
            private readonly Dictionary<string, object> gltf;
            private readonly int binStart, binLength;

            public Glb(string path, byte[] file)
            {
                this.path = path;
                this.file = file;
                if (file.Length < HeaderBytes + ChunkHeaderBytes || BitConverter.ToUInt32(file, 0) != Magic)
                    Fail("not a glTF binary (no 'glTF' header)");
                if (BitConverter.ToUInt32(file, 4) != 2) Fail("glTF binary version " + BitConverter.ToUInt32(file, 4) + ", expected 2");
                int jsonLength = (int)BitConverter.ToUInt32(file, HeaderBytes);
                if (BitConverter.ToUInt32(file, HeaderBytes + 4) != JsonChunk || jsonLength < 0 ||
                    HeaderBytes + ChunkHeaderBytes + (long)jsonLength > file.Length)
                    Fail("the first chunk is not a whole JSON chunk");
                try
                {
                    gltf = MiniJson.Parse(Encoding.UTF8.GetString(file, HeaderBytes + ChunkHeaderBytes, jsonLength).TrimEnd(' ', '\0'))
                        as Dictionary<string, object>;
                }
                catch (FormatException e) { Fail("its JSON chunk is not valid JSON: " + e.Message); }
                if (gltf == null) Fail("its JSON chunk is not an object");
                int bin = HeaderBytes + ChunkHeaderBytes + jsonLength;
                if (bin + ChunkHeaderBytes > file.Length || BitConverter.ToUInt32(file, bin + 4) != BinChunk) Fail("no binary chunk");
                binLength = (int)BitConverter.ToUInt32(file, bin);
                binStart = bin + ChunkHeaderBytes;
                if (binLength < 0 || binStart + (long)binLength > file.Length) Fail("the binary chunk runs past the end of the file");
            }

            private void Fail(string why) { throw new PropBundleException(path, why); }

            public BlendShapeMesh Mesh()
            {
                Dictionary<string, object> mesh = Obj(At(List(gltf, "meshes", "glTF"), 0, "meshes"), "meshes[0]");
                string[] targetNames = TargetNames(mesh);
                List<object> primitives = List(mesh, "primitives", "meshes[0]");
                List<object> materials = gltf.ContainsKey("materials") ? List(gltf, "materials", "glTF") : new List<object>();
                var positions = new List<float>();
                var triangles = new List<int>();
                var sections = new List<int>();
                var deltas = new List<float>[targetNames.Length];
                for (int t = 0; t < deltas.Length; t++) deltas[t] = new List<float>();
                var sectionNames = new string[primitives.Count];
                for (int p = 0; p < primitives.Count; p++)
                {
                    string where = "meshes[0].primitives[" + p + "]";
                    Dictionary<string, object> prim = Obj(primitives[p], where);
                    float[] v = Floats(Index(Obj(Field(prim, "attributes", where), where + ".attributes"), "POSITION", where), 3, where);
                    int vertexCount = v.Length / 3, offset = positions.Count / 3;
                    foreach (int i in Indices(Index(prim, "indices", where), where))
                    {
                        if (i >= vertexCount) Fail(where + ": an index points past the vertices");
                        triangles.Add(i + offset);
                    }
                    List<object> targets = prim.ContainsKey("targets") && prim["targets"] != null ? List(prim, "targets", where) : new List<object>();
                    if (targets.Count != targetNames.Length)
                        Fail(where + ": " + targets.Count + " morph targets, extras.targetNames has " + targetNames.Length);
                    for (int t = 0; t < targets.Count; t++)
                    {
                        float[] d = Floats(Index(Obj(targets[t], where + ".targets"), "POSITION", where + ".targets[" + t + "]"), 3, where);
                        if (d.Length != v.Length) Fail(where + ".targets[" + t + "]: " + d.Length / 3 + " deltas for " + vertexCount + " vertices");
                        deltas[t].AddRange(d);
                    }
                    positions.AddRange(v);
                    for (int k = 0; k < vertexCount; k++) sections.Add(p);
                    sectionNames[p] = MaterialName(prim, materials, p);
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
                object extras, names;
                var e = mesh.TryGetValue("extras", out extras) ? extras as Dictionary<string, object> : null;
                if (e == null || !e.TryGetValue("targetNames", out names)) return new string[0];
                var list = names as List<object>;
                if (list == null) Fail("meshes[0].extras.targetNames must be an array of names");
                var result = new string[list.Count];
                for (int i = 0; i < list.Count; i++)
                {
                    result[i] = list[i] as string;
                    if (result[i] == null) Fail("meshes[0].extras.targetNames[" + i + "] must be a string");
                }
                return result;
            }

            private string MaterialName(Dictionary<string, object> prim, List<object> materials, int p)
            {
                object m;
                if (!prim.TryGetValue("material", out m) || m == null) return "section" + p;
                var material = Obj(At(materials, ToInt(m, "meshes[0].primitives[" + p + "].material"), "materials"), "materials");
                object name;
                return material.TryGetValue("name", out name) && name is string && ((string)name).Length > 0 ? (string)name : "section" + p;
            }

            // One accessor's bytes: its component type, element width and where they lie in the binary chunk.
            private void Accessor(int index, out int componentType, out int width, out int count, out int start, out int stride, string where)
            {
                string at = where + ": accessor " + index;
                Dictionary<string, object> a = Obj(At(List(gltf, "accessors", "glTF"), index, "accessors"), at);
                componentType = ToInt(Field(a, "componentType", at), at + ".componentType");
                count = ToInt(Field(a, "count", at), at + ".count");
                string type = Field(a, "type", at) as string;
                width = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : 0;
                if (width == 0) Fail(at + " has type " + type + ", expected SCALAR or VEC3");
                Dictionary<string, object> view = Obj(At(List(gltf, "bufferViews", "glTF"), ToInt(Field(a, "bufferView", at), at + ".bufferView"), "bufferViews"), at);
                start = Optional(view, "byteOffset") + Optional(a, "byteOffset");
                int size = componentType == UnsignedShort ? 2 : 4;
                stride = Optional(view, "byteStride");
                if (stride == 0) stride = size * width;
                long end = binStart + (long)start + (long)stride * Math.Max(0, count - 1) + (long)size * width;
                if (count < 0 || start < 0 || count > 0 && end > binStart + (long)binLength) Fail(at + " runs past the binary chunk");
                start += binStart;
            }

            private float[] Floats(int accessor, int expectedWidth, string where)
            {
                int type, width, count, start, stride;
                Accessor(accessor, out type, out width, out count, out start, out stride, where);
                if (type != Float || width != expectedWidth) Fail(where + ": accessor " + accessor + " must be float VEC3");
                var result = new float[count * width];
                for (int i = 0; i < count; i++)
                    for (int c = 0; c < width; c++) result[i * width + c] = BitConverter.ToSingle(file, start + i * stride + 4 * c);
                return result;
            }

            private int[] Indices(int accessor, string where)
            {
                int type, width, count, start, stride;
                Accessor(accessor, out type, out width, out count, out start, out stride, where);
                if (width != 1 || type != UnsignedInt && type != UnsignedShort) Fail(where + ": indices must be uint32 or uint16 scalars");
                var result = new int[count];
                for (int i = 0; i < count; i++)
                {
                    long v = type == UnsignedInt ? BitConverter.ToUInt32(file, start + i * stride) : BitConverter.ToUInt16(file, start + i * stride);
                    if (v > int.MaxValue) Fail(where + ": index " + v + " out of range");
                    result[i] = (int)v;
                }
                return result;
            }

            private int Index(Dictionary<string, object> o, string field, string where) { return ToInt(Field(o, field, where), where + "." + field); }

            private object Field(Dictionary<string, object> o, string field, string where)
            {
                object v;
                if (!o.TryGetValue(field, out v)) Fail(where + " has no " + field);
                return v;
            }

            private int Optional(Dictionary<string, object> o, string field)
            {
                object v;
                return o.TryGetValue(field, out v) ? ToInt(v, field) : 0;
            }

            private List<object> List(Dictionary<string, object> o, string field, string where)
            {
                var l = Field(o, field, where) as List<object>;
                if (l == null) Fail(where + "." + field + " must be an array");
                return l;
            }

            private object At(List<object> list, int index, string what)
            {
                if (index < 0 || index >= list.Count) Fail(what + "[" + index + "] does not exist");
                return list[index];
            }

            private Dictionary<string, object> Obj(object o, string where)
            {
                var d = o as Dictionary<string, object>;
                if (d == null) Fail(where + " must be an object");
                return d;
            }

            private int ToInt(object o, string where)
            {
                var n = o as MiniJson.JsonNumber;
                int v = 0;
                if (n == null || !int.TryParse(n.Text, out v)) Fail(where + " must be an integer");
                return v;
            }
        }
    }
}
