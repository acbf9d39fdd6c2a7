using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.IO;
using NUnit.Framework;
using VRProp.Bundles;

namespace VRProp.Tests
{
    /// <summary>Prop bundles and their meshes read in C# as the Python reference loader reads them; bad bundles named.</summary>
    [TestFixture]
    public class BundleTests
    {
        private static readonly string[] Props = { "box", "cup", "pizza", "sponge" };
        private const float DeformTolerance = 1e-6f;  // float32 sums in another order; the mesh is in metres

        // What the reference loader reads, and the mesh it deforms for fixed weights, as JSON.
        private const string ReferenceScript =
            "import json, sys, numpy as np\n" +
            "from vrprop.props import bundle\n" +
            "m = bundle.load(sys.argv[1]).model\n" +
            "w = np.linspace(0.3, 0.9, m.n_weights)\n" +
            "print(json.dumps({'vertices': m.vertices.ravel().tolist(), 'faces': m.faces.ravel().tolist(),\n" +
            "  'sections': m.vertex_sections.tolist(), 'names': list(m.blend_shape_names), 'weights': w.tolist(),\n" +
            "  'deltas': [b.ravel().tolist() for b in (m.blend_shapes if m.n_weights else [])],\n" +
            "  'deformed': m.deformed(w).ravel().tolist()}))\n";

        private static Dictionary<string, object> Reference(string bundle)
        {
            string script = Path.Combine(Path.GetTempPath(), "vrprop_reference_mesh.py");
            File.WriteAllText(script, ReferenceScript);
            var psi = new ProcessStartInfo(TestEnvironment.Repo(".venv/bin/python"), "\"" + script + "\" \"" + bundle + "\"")
            {
                UseShellExecute = false, RedirectStandardOutput = true, RedirectStandardError = true,
            };
            using (Process p = Process.Start(psi))
            {
                string stdout = p.StandardOutput.ReadToEnd();
                string stderr = p.StandardError.ReadToEnd();
                p.WaitForExit();
                Assert.AreEqual(0, p.ExitCode, "the reference loader failed: " + stderr);
                return (Dictionary<string, object>)MiniJson.Parse(stdout);
            }
        }

        private static float[] Floats(object list)
        {
            var l = (List<object>)list;
            var a = new float[l.Count];
            for (int i = 0; i < a.Length; i++) a[i] = (float)((MiniJson.JsonNumber)l[i]).AsDouble;
            return a;
        }

        [Test]
        public void EveryShippedMeshIsTheReferenceLoadersVerticesDeltasAndDeformation()
        {
            foreach (string prop in Props)
            {
                PropBundle bundle = PropBundle.Load(TestEnvironment.Repo("samples/props/" + prop));
                Assert.AreEqual(prop, bundle.Name);
                BlendShapeMesh mesh = bundle.LoadMesh();
                Dictionary<string, object> reference = Reference(bundle.Folder);

                Assert.AreEqual(Floats(reference["vertices"]), mesh.Positions, prop + " vertices");  // exact: the same float32s
                float[] faces = Floats(reference["faces"]);
                Assert.AreEqual(faces.Length, mesh.Triangles.Length, prop + " triangles");
                for (int i = 0; i < faces.Length; i++) Assert.AreEqual((int)faces[i], mesh.Triangles[i], prop + " index " + i);
                float[] sections = Floats(reference["sections"]);
                Assert.AreEqual(sections.Length, mesh.VertexSections.Length, prop + " vertex sections");
                for (int i = 0; i < sections.Length; i++) Assert.AreEqual((int)sections[i], mesh.VertexSections[i], prop + " section of vertex " + i);
                var names = (List<object>)reference["names"];
                Assert.AreEqual(names.ToArray(), bundle.BlendShapes, prop + " blend shapes");
                var deltas = (List<object>)reference["deltas"];
                Assert.AreEqual(deltas.Count, mesh.Deltas.Length, prop + " morph targets");
                for (int t = 0; t < deltas.Count; t++) Assert.AreEqual(Floats(deltas[t]), mesh.Deltas[t], prop + " deltas of " + names[t]);

                float[] deformed = new float[mesh.Positions.Length];
                mesh.Deform(Floats(reference["weights"]), deformed);
                float[] expected = Floats(reference["deformed"]);
                Assert.AreEqual(expected.Length, deformed.Length, prop + " deformed coordinates");
                for (int k = 0; k < expected.Length; k++) Assert.AreEqual(expected[k], deformed[k], DeformTolerance, prop + " deformed coordinate " + k);
            }
        }

        [Test]
        public void DeformingWithWeightsMovesTheVerticesAndZeroWeightsGiveTheNeutralMesh()
        {
            BlendShapeMesh mesh = PropBundle.Load(TestEnvironment.Repo("samples/props/pizza")).LoadMesh();
            var into = new float[mesh.Positions.Length];
            mesh.Deform(new float[] { 0, 0 }, into);
            Assert.AreEqual(mesh.Positions, into);
            mesh.Deform(new float[] { 1, 0 }, into);
            double moved = 0;
            for (int k = 0; k < into.Length; k++) moved = Math.Max(moved, Math.Abs(into[k] - mesh.Positions[k]));
            Assert.Greater(moved, 0.005, "a full fold moves the pizza's vertices by millimetres at least");
            Assert.Throws<ArgumentException>(() => mesh.Deform(new float[] { 1 }, into));
            Assert.Throws<ArgumentException>(() => mesh.Deform(new float[] { 1, 0 }, new float[3]));
        }

        private static string CopyOfBundle(string prop)
        {
            string dir = Path.Combine(Path.GetTempPath(), "vrprop_bundle_" + Guid.NewGuid().ToString("N"));
            Directory.CreateDirectory(dir);
            foreach (string f in Directory.GetFiles(TestEnvironment.Repo("samples/props/" + prop)))
                File.Copy(f, Path.Combine(dir, Path.GetFileName(f)));
            return dir;
        }

        private static string LoadError(string dir, bool mesh = false)
        {
            var e = Assert.Throws<PropBundleException>(() =>
            {
                PropBundle b = PropBundle.Load(dir);
                if (mesh) b.LoadMesh();
            });
            return e.Message;
        }

        [Test]
        public void ABadBundleIsNamedByFileAndField()
        {
            string dir = CopyOfBundle("pizza");
            try
            {
                string json = File.ReadAllText(Path.Combine(dir, "prop.json"));
                StringAssert.Contains("missing", LoadError(Path.Combine(dir, "nowhere")));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Substring(0, json.Length / 2));
                StringAssert.Contains("prop.json: not valid JSON", LoadError(dir));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Replace("\"vrprop-prop\"", "\"other\""));
                StringAssert.Contains("prop.json: format must be 'vrprop-prop'", LoadError(dir));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Replace("\"name\": \"pizza\"", "\"name\": \"pi zza\""));
                StringAssert.Contains("prop.json: name 1-64 characters", LoadError(dir));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Replace("\"droop\"", "\"fold\""));
                StringAssert.Contains("blend_shapes must be distinct", LoadError(dir));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Replace("\"droop\"", "\"sag\""));
                StringAssert.Contains("mesh.glb: morph targets [fold, droop] do not match prop.json: blend_shapes [fold, sag]", LoadError(dir, mesh: true));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json.Replace("\"mesh.glb\"", "\"gone.glb\""));
                StringAssert.Contains("prop.json: mesh names", LoadError(dir));

                File.WriteAllText(Path.Combine(dir, "prop.json"), json);
                byte[] glb = File.ReadAllBytes(Path.Combine(dir, "mesh.glb"));
                File.WriteAllBytes(Path.Combine(dir, "mesh.glb"), new byte[] { 1, 2, 3 });
                StringAssert.Contains("mesh.glb: not a glTF binary", LoadError(dir, mesh: true));
                var cut = new byte[glb.Length - 100];
                Array.Copy(glb, cut, cut.Length);
                File.WriteAllBytes(Path.Combine(dir, "mesh.glb"), cut);
                StringAssert.Contains("runs past the end of the file", LoadError(dir, mesh: true));
            }
            finally
            {
                Directory.Delete(dir, true);
            }
        }

        [Test]
        public void EveryTruncationOfAMeshIsAnErrorNeverACrash()
        {
            byte[] glb = File.ReadAllBytes(TestEnvironment.Repo("samples/props/box/mesh.glb"));
            string file = Path.Combine(Path.GetTempPath(), "vrprop_truncated_" + Guid.NewGuid().ToString("N") + ".glb");
            try
            {
                int refused = 0;
                for (int length = 0; length < glb.Length; length += 7)
                {
                    var cut = new byte[length];
                    Array.Copy(glb, cut, length);
                    File.WriteAllBytes(file, cut);
                    Assert.Throws<PropBundleException>(() => BlendShapeMesh.ReadGlb(file), "length " + length);
                    refused++;
                }
                Assert.Greater(refused, 100);
            }
            finally
            {
                File.Delete(file);
            }
        }
    }
}
