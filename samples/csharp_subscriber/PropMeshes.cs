// VRPropMeshes: receive prop states and deform each prop's mesh on the CPU, without an engine.
//
//   mono VRPropMeshes.exe --props samples/props [--rig R] [--config zenoh.json5] [--port 7447] [--listen]
//                         [--count N] [--duration S] [--idle S] [--obj DIR] [--json]
//
// For every prop bundle under --props it reads mesh.glb (neutral vertices and blend shapes), then for
// each received state applies the pose and weights through the same PropBinding a Unity project uses,
// and once a second prints per prop the deformed mesh's bounding box and centroid in Unity's frame.
// At the end --obj DIR writes each prop's last deformed, posed mesh as DIR/<prop>.obj (metres, in the
// state's own right-handed frame, which other tools expect of OBJ), and --json prints one JSON line per
// prop. A recording plays into it with `vrprop replay FILE.mcap`.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Text;
using VRProp.Binding;
using VRProp.Bundles;
using VRProp.Protocol;
using VRProp.Transport;

namespace VRProp.Samples
{
    /// <summary>One prop's mesh driven by a PropBinding: the binding's pose and weights, deformed on demand.</summary>
    internal sealed class CpuPropMesh : IPoseTarget, IBlendShapeTarget
    {
        private const float EngineWeightScale = 100;  // the binding speaks Unity's 0-100

        public readonly PropBundle Bundle;
        public readonly BlendShapeMesh Mesh;
        public readonly float[] Weights;
        public Vec3 Position;
        public Quat Rotation = new Quat(0, 0, 0, 1);
        public Frame Frame;
        public bool Posed;
        private readonly float[] deformed;

        public CpuPropMesh(PropBundle bundle)
        {
            Bundle = bundle;
            Mesh = bundle.LoadMesh();
            Weights = new float[Mesh.Deltas.Length];
            deformed = new float[Mesh.Positions.Length];
        }

        public int BlendShapeIndex(string name) { return Array.IndexOf(Mesh.TargetNames, name); }
        public void SetBlendShapeWeight(int index, float weight) { Weights[index] = weight / EngineWeightScale; }
        public void SetOpacity(float opacity) { }

        public void SetPose(Frame frame, Vec3 position, Quat rotation, bool applyPosition, bool applyRotation)
        {
            Frame = frame;
            Position = position;
            Rotation = rotation;
            Posed = true;
        }

        /// <summary>The deformed mesh posed in Unity's frame: p_u + q_u (M v), with M the frame's axis change.</summary>
        public float[] UnityVertices()
        {
            Mesh.Deform(Weights, deformed);
            var result = new float[deformed.Length];
            for (int k = 0; k < deformed.Length; k += 3)
            {
                Vec3 v = CoordinateConversion.ToUnity(Frame, new Vec3(deformed[k], deformed[k + 1], deformed[k + 2]));
                Vec3 r = Rotate(Rotation, v);
                result[k] = Position.X + r.X;
                result[k + 1] = Position.Y + r.Y;
                result[k + 2] = Position.Z + r.Z;
            }
            return result;
        }

        internal static Vec3 Rotate(Quat q, Vec3 v)
        {
            // v + 2 w (u x v) + 2 u x (u x v), u the vector part
            float cx = q.Y * v.Z - q.Z * v.Y, cy = q.Z * v.X - q.X * v.Z, cz = q.X * v.Y - q.Y * v.X;
            float dx = q.Y * cz - q.Z * cy, dy = q.Z * cx - q.X * cz, dz = q.X * cy - q.Y * cx;
            return new Vec3(v.X + 2 * (q.W * cx + dx), v.Y + 2 * (q.W * cy + dy), v.Z + 2 * (q.W * cz + dz));
        }
    }

    public static class PropMeshes
    {
        private sealed class Args
        {
            public string Props, Rig, Config, Obj;
            public ushort Port = 7447;
            public bool Listen, Json;
            public long Count = -1;
            public double Duration = -1, Idle = -1;
        }

        public static int Main(string[] argv)
        {
            Args a;
            try { a = Parse(argv); }
            catch (ArgumentException e)
            {
                Console.Error.WriteLine("VRPropMeshes: " + e.Message);
                return 2;
            }
            var meshes = new Dictionary<string, CpuPropMesh>();
            var bindings = new List<PropBinding>();
            try
            {
                foreach (string folder in Directory.GetDirectories(a.Props))
                {
                    if (!File.Exists(Path.Combine(folder, "prop.json"))) continue;
                    var m = new CpuPropMesh(PropBundle.Load(folder));
                    meshes[m.Bundle.Name] = m;
                    bindings.Add(new PropBinding(m.Bundle.Name, m.Bundle.BlendShapes, m, m, new PropBindingOptions { StaleSeconds = float.MaxValue }));
                }
            }
            catch (Exception e) when (e is PropBundleException || e is IOException)
            {
                Console.Error.WriteLine("VRPropMeshes: " + e.Message);
                return 2;
            }
            if (meshes.Count == 0)
            {
                Console.Error.WriteLine("VRPropMeshes: no prop bundles (folders with prop.json) under " + a.Props);
                return 2;
            }
            try
            {
                Run(a, meshes, bindings);
            }
            catch (VRPropException e)
            {
                Console.Error.WriteLine("VRPropMeshes: " + e.Message);
                return 1;
            }
            return 0;
        }

        private static void Run(Args a, Dictionary<string, CpuPropMesh> meshes, List<PropBinding> bindings)
        {
            string key = KeyExpressions.For(a.Rig);
            var lastStates = new Dictionary<string, PropState>();
            using (var session = new Session(new SessionOptions { ConfigFile = a.Config, Listen = a.Listen, Port = a.Port }))
            using (var sub = new PropStateSubscriber(session, key))
            {
                Console.Error.WriteLine("VRPropMeshes: " + meshes.Count + " props (" + string.Join(", ", new List<string>(meshes.Keys).ToArray()) +
                                        "), listening on " + key);
                var start = DateTime.UtcNow;
                DateTime lastArrival = start, lastPrint = start;
                while ((a.Count < 0 || sub.Messages < a.Count) && (a.Duration < 0 || (DateTime.UtcNow - start).TotalSeconds < a.Duration))
                {
                    if (sub.Poll(50) > 0) lastArrival = DateTime.UtcNow;
                    else if (a.Idle > 0 && sub.Messages > 0 && (DateTime.UtcNow - lastArrival).TotalSeconds > a.Idle) break;
                    foreach (PropBinding b in bindings) b.Update(sub, 0);
                    if ((DateTime.UtcNow - lastPrint).TotalSeconds >= 1)
                    {
                        lastPrint = DateTime.UtcNow;
                        if (!a.Json) PrintStatus(meshes, bindings);
                    }
                }
                foreach (PropBinding b in bindings)
                {
                    b.Update(sub, 0);
                    PropState s;
                    if (sub.TryGetLatest(b.PropId, out s)) lastStates[b.PropId] = s;
                }
                Console.Error.WriteLine("VRPropMeshes: " + sub.Messages + " messages, " + sub.DecodeErrors + " malformed");
            }
            if (!a.Json) PrintStatus(meshes, bindings);
            foreach (CpuPropMesh m in meshes.Values)
            {
                PropState s;
                lastStates.TryGetValue(m.Bundle.Name, out s);
                if (a.Json) Console.WriteLine(Json(m, s));
                if (a.Obj != null && m.Posed) WriteObj(m, s, Path.Combine(a.Obj, m.Bundle.Name + ".obj"));
            }
        }

        private static void Bounds(float[] v, out Vec3 min, out Vec3 max, out Vec3 centroid)
        {
            float[] lo = { float.MaxValue, float.MaxValue, float.MaxValue }, hi = { float.MinValue, float.MinValue, float.MinValue };
            double[] sum = new double[3];
            for (int k = 0; k < v.Length; k++)
            {
                int c = k % 3;
                lo[c] = Math.Min(lo[c], v[k]);
                hi[c] = Math.Max(hi[c], v[k]);
                sum[c] += v[k];
            }
            int n = Math.Max(1, v.Length / 3);
            min = new Vec3(lo[0], lo[1], lo[2]);
            max = new Vec3(hi[0], hi[1], hi[2]);
            centroid = new Vec3((float)(sum[0] / n), (float)(sum[1] / n), (float)(sum[2] / n));
        }

        private static void PrintStatus(Dictionary<string, CpuPropMesh> meshes, List<PropBinding> bindings)
        {
            foreach (PropBinding b in bindings)
            {
                CpuPropMesh m = meshes[b.PropId];
                if (!m.Posed)
                {
                    Console.WriteLine(b.PropId + ": no state yet");
                    continue;
                }
                Vec3 min, max, centroid;
                Bounds(m.UnityVertices(), out min, out max, out centroid);
                Console.WriteLine(string.Format(CultureInfo.InvariantCulture,
                    "{0}: {1}, centroid ({2:F3}, {3:F3}, {4:F3}) m, box ({5:F3}, {6:F3}, {7:F3})..({8:F3}, {9:F3}, {10:F3}), weights [{11}] (Unity frame, {12})",
                    b.PropId, b.Status == BindingStatus.Following ? "following" : "lost", centroid.X, centroid.Y, centroid.Z,
                    min.X, min.Y, min.Z, max.X, max.Y, max.Z, string.Join(", ", Array.ConvertAll(m.Weights, w => w.ToString("F2", CultureInfo.InvariantCulture))),
                    m.Frame == Frame.World ? "under the board" : "under the camera"));
            }
            Console.Out.Flush();
        }

        private static string Num(float x) { return x.ToString("R", CultureInfo.InvariantCulture); }
        private static string Vec(Vec3 v) { return "[" + Num(v.X) + "," + Num(v.Y) + "," + Num(v.Z) + "]"; }

        private static string Json(CpuPropMesh m, PropState s)
        {
            var sb = new StringBuilder("{\"prop\":\"" + m.Bundle.Name + "\",\"vertices\":" + m.Mesh.VertexCount);
            if (m.Posed && s != null)
            {
                Vec3 min, max, centroid;
                Bounds(m.UnityVertices(), out min, out max, out centroid);
                sb.Append(",\"frame\":\"" + (s.Frame == Frame.World ? "world" : "camera") + "\"");
                sb.Append(",\"state_position\":" + Vec(s.Position));
                sb.Append(",\"state_orientation\":[" + Num(s.Orientation.X) + "," + Num(s.Orientation.Y) + "," + Num(s.Orientation.Z) + "," + Num(s.Orientation.W) + "]");
                sb.Append(",\"weights\":[" + string.Join(",", Array.ConvertAll(m.Weights, Num)) + "]");
                sb.Append(",\"centroid\":" + Vec(centroid) + ",\"min\":" + Vec(min) + ",\"max\":" + Vec(max));
            }
            return sb.Append("}").ToString();
        }

        // The posed mesh in the state's own frame (right-handed, metres): p + R v for every deformed vertex.
        private static void WriteObj(CpuPropMesh m, PropState s, string path)
        {
            var deformed = new float[m.Mesh.Positions.Length];
            m.Mesh.Deform(m.Weights, deformed);
            var sb = new StringBuilder("# VRProp " + m.Bundle.Name + ", weights [" + string.Join(", ", Array.ConvertAll(m.Weights, Num)) +
                                       "], metres, " + (s != null && s.Frame == Frame.World ? "world (board) frame" : "camera frame") + "\n");
            for (int k = 0; k < deformed.Length; k += 3)
            {
                Vec3 v = new Vec3(deformed[k], deformed[k + 1], deformed[k + 2]);
                if (s != null)
                {
                    Vec3 r = CpuPropMesh.Rotate(s.Orientation, v);
                    v = new Vec3(s.Position.X + r.X, s.Position.Y + r.Y, s.Position.Z + r.Z);
                }
                sb.Append("v ").Append(Num(v.X)).Append(' ').Append(Num(v.Y)).Append(' ').Append(Num(v.Z)).Append('\n');
            }
            int[] t = m.Mesh.Triangles;
            for (int i = 0; i < t.Length; i += 3) sb.Append("f ").Append(t[i] + 1).Append(' ').Append(t[i + 1] + 1).Append(' ').Append(t[i + 2] + 1).Append('\n');
            Directory.CreateDirectory(Path.GetDirectoryName(Path.GetFullPath(path)));
            File.WriteAllText(path, sb.ToString());
        }

        private static Args Parse(string[] argv)
        {
            var a = new Args();
            for (int i = 0; i < argv.Length; i++)
            {
                string flag = argv[i];
                Func<string> value = () =>
                {
                    if (i + 1 >= argv.Length) throw new ArgumentException(flag + " needs a value");
                    return argv[++i];
                };
                switch (flag)
                {
                    case "--props": a.Props = value(); break;
                    case "--rig": a.Rig = value(); break;
                    case "--config": a.Config = value(); break;
                    case "--obj": a.Obj = value(); break;
                    case "--port": a.Port = ushort.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--listen": a.Listen = true; break;
                    case "--json": a.Json = true; break;
                    case "--count": a.Count = long.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--duration": a.Duration = double.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--idle": a.Idle = double.Parse(value(), CultureInfo.InvariantCulture); break;
                    default: throw new ArgumentException("unknown option " + flag + " (see the comment at the top of PropMeshes.cs)");
                }
            }
            if (a.Props == null) throw new ArgumentException("--props DIR is needed (a folder of prop bundles, e.g. samples/props)");
            if (!Directory.Exists(a.Props)) throw new ArgumentException("--props " + a.Props + ": no such folder");
            return a;
        }
    }
}
