using System;

namespace VRProp.Bundles
{
    /// <summary>
    /// A prop's neutral mesh and its blend shapes (morph-target position deltas), for deforming on
    /// the CPU without an engine: V = V_neutral + sum_i w_i B_i, the reference's formula
    /// (python/vrprop/props/model.py). Vertices of every section are concatenated in primitive order,
    /// as the reference loader does, so vertex k here is vertex k there.
    /// </summary>
    public sealed class BlendShapeMesh
    {
        /// <summary>Neutral positions, metres, x y z per vertex (the bundle's own frame).</summary>
        public readonly float[] Positions;
        /// <summary>Deltas[i]: blend shape i's displacement, x y z per vertex.</summary>
        public readonly float[][] Deltas;
        /// <summary>Triangles, three vertex indices each, into Positions.</summary>
        public readonly int[] Triangles;
        /// <summary>The section (material) of each vertex.</summary>
        public readonly int[] VertexSections;
        public readonly string[] TargetNames;
        public readonly string[] SectionNames;

        internal BlendShapeMesh(float[] positions, float[][] deltas, int[] triangles, int[] vertexSections,
                                string[] targetNames, string[] sectionNames)
        {
            Positions = positions;
            Deltas = deltas;
            Triangles = triangles;
            VertexSections = vertexSections;
            TargetNames = targetNames;
            SectionNames = sectionNames;
        }

        public int VertexCount { get { return Positions.Length / 3; } }

        /// <summary>Reads a bundle's mesh.glb; PropBundleException naming the file and what is wrong.</summary>
        public static BlendShapeMesh ReadGlb(string path) { return GlbReader.Read(path); }

        /// <summary>
        /// Writes the deformed positions for `weights` (one per blend shape, 0-1) into `into`
        /// (3 floats per vertex); allocates nothing, so it can run every frame.
        /// </summary>
        public void Deform(float[] weights, float[] into)
        {
            if (weights == null || weights.Length != Deltas.Length)
                throw new ArgumentException("expected " + Deltas.Length + " weights, got " + (weights == null ? "none" : weights.Length.ToString()), "weights");
            if (into == null || into.Length != Positions.Length)
                throw new ArgumentException("expected a buffer of " + Positions.Length + " floats", "into");
            Array.Copy(Positions, into, Positions.Length);
            for (int t = 0; t < Deltas.Length; t++)
            {
                float w = weights[t];
                if (w == 0) continue;
                float[] d = Deltas[t];
                for (int k = 0; k < into.Length; k++) into[k] += w * d[k];
            }
        }
    }
}
