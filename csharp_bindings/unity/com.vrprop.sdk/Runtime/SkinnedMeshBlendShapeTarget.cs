using UnityEngine;
using VRProp.Binding;

namespace VRProp.Unity
{
    /// <summary>Blend-shape weights onto a SkinnedMeshRenderer, by the names its mesh gives them.</summary>
    public sealed class SkinnedMeshBlendShapeTarget : IBlendShapeTarget
    {
        private readonly SkinnedMeshRenderer renderer;

        public SkinnedMeshBlendShapeTarget(SkinnedMeshRenderer renderer) { this.renderer = renderer; }

        public int BlendShapeIndex(string name)
        {
            Mesh mesh = renderer.sharedMesh;
            return mesh == null ? -1 : mesh.GetBlendShapeIndex(name);
        }

        public void SetBlendShapeWeight(int index, float weight) { renderer.SetBlendShapeWeight(index, weight); }
    }
}
