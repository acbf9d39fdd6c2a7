using UnityEngine;
using VRProp.Binding;
using VRProp.Protocol;

namespace VRProp.Unity
{
    /// <summary>
    /// Moves a Transform to a prop's pose, under the anchor of the frame it was measured in (the
    /// board's Transform for world poses, the camera's for camera-frame poses; none: the parent),
    /// and shows, fades or hides its renderers.
    /// </summary>
    public sealed class TransformPoseTarget : IPoseTarget
    {
        private static readonly string[] ColorProperties = { "_BaseColor", "_Color" };  // URP/HDRP, then built-in

        private readonly Transform target;
        private readonly Transform worldAnchor, cameraAnchor;
        private readonly Renderer[] renderers;
        private readonly MaterialPropertyBlock block = new MaterialPropertyBlock();

        public TransformPoseTarget(Transform target, Transform worldAnchor, Transform cameraAnchor)
        {
            this.target = target;
            this.worldAnchor = worldAnchor;
            this.cameraAnchor = cameraAnchor;
            renderers = target.GetComponentsInChildren<Renderer>(true);
        }

        public void SetPose(Frame frame, Vec3 position, Quat rotation, bool applyPosition, bool applyRotation)
        {
            var p = new Vector3(position.X, position.Y, position.Z);
            var q = new Quaternion(rotation.X, rotation.Y, rotation.Z, rotation.W);
            Transform anchor = frame == Frame.World ? worldAnchor : cameraAnchor;
            if (anchor == null)
            {
                if (applyPosition) target.localPosition = p;
                if (applyRotation) target.localRotation = q;
                return;
            }
            if (applyPosition) target.position = anchor.TransformPoint(p);
            if (applyRotation) target.rotation = anchor.rotation * q;
        }

        public void SetOpacity(float opacity)
        {
            foreach (Renderer r in renderers)
            {
                r.enabled = opacity > 0;
                if (opacity <= 0 || r.sharedMaterial == null) continue;
                foreach (string property in ColorProperties)
                {
                    if (!r.sharedMaterial.HasProperty(property)) continue;
                    Color c = r.sharedMaterial.GetColor(property);
                    c.a *= opacity;  // seen only with a transparent material; opaque ones just stay until hidden
                    r.GetPropertyBlock(block);
                    block.SetColor(property, c);
                    r.SetPropertyBlock(block);
                    break;
                }
            }
        }
    }
}
