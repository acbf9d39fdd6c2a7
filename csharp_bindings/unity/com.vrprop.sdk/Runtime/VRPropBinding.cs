using UnityEngine;
using VRProp.Binding;

namespace VRProp.Unity
{
    /// <summary>
    /// Makes this GameObject follow one prop: its Transform takes the pose, its SkinnedMeshRenderer
    /// the blend-shape weights (0-1 become Unity's 0-100, matched by the bundle's blend-shape names).
    /// Applied in LateUpdate on the main thread from the source's newest state; a lost or stale prop
    /// is held, hidden or faded. The bundle importer fills Prop Id and Blend Shapes.
    /// </summary>
    [AddComponentMenu("VRProp/VRProp Binding")]
    public sealed class VRPropBinding : MonoBehaviour
    {
        [Tooltip("Where states come from: a VRPropSubscriber or a VRPropTracker.")]
        public VRPropSource source;
        [Tooltip("The prop's id: its bundle's name (prop.json: name).")]
        public string propId = "";
        [Tooltip("The bundle's blend shapes in order (prop.json: blend_shapes): weight i drives the mesh's shape of name i.")]
        public string[] blendShapes = new string[0];
        [Tooltip("Receives the weights; empty: the first SkinnedMeshRenderer below this object.")]
        public SkinnedMeshRenderer skinnedMesh;
        [Tooltip("The board's Transform in the scene: world-frame poses are placed under it. Empty: under this object's parent.")]
        public Transform worldAnchor;
        [Tooltip("The camera's Transform: camera-frame poses (no board seen) are placed under it. Empty: under this object's parent.")]
        public Transform cameraAnchor;
        public bool applyPosition = true;
        public bool applyRotation = true;
        public bool applyWeights = true;
        [Tooltip("Time constant of extra smoothing, seconds (0: none; the tracker may smooth already).")]
        [Min(0)] public float smoothingSeconds;
        [Tooltip("What the object does while its prop is lost.")]
        public LostBehaviour whenLost = LostBehaviour.Hold;
        [Min(0)] public float fadeSeconds = 0.5f;
        [Tooltip("No new state for this long counts as lost.")]
        [Min(0)] public float staleSeconds = 0.5f;

        private PropBinding binding;

        /// <summary>Where the binding stood after the last frame.</summary>
        public BindingStatus Status { get { return binding == null ? BindingStatus.NeverSeen : binding.Status; } }

        private void OnEnable() { Rebind(); }

        /// <summary>Builds the binding from the fields (call after changing them at run time).</summary>
        public void Rebind()
        {
            if (string.IsNullOrEmpty(propId))
            {
                Debug.LogWarning("VRProp: a VRPropBinding without a prop id follows nothing", this);
                binding = null;
                return;
            }
            SkinnedMeshRenderer mesh = skinnedMesh != null ? skinnedMesh : GetComponentInChildren<SkinnedMeshRenderer>();
            var options = new PropBindingOptions
            {
                ApplyPosition = applyPosition, ApplyRotation = applyRotation, ApplyWeights = applyWeights,
                SmoothingSeconds = smoothingSeconds, WhenLost = whenLost, FadeSeconds = fadeSeconds, StaleSeconds = staleSeconds,
            };
            IBlendShapeTarget shapes = mesh == null ? null : new SkinnedMeshBlendShapeTarget(mesh);
            if (mesh == null && blendShapes != null && blendShapes.Length > 0 && applyWeights)
                Debug.LogWarning("VRProp: prop " + propId + " has blend shapes but no SkinnedMeshRenderer is bound; weights are not applied", this);
            binding = new PropBinding(propId, blendShapes, new TransformPoseTarget(transform, worldAnchor, cameraAnchor), shapes, options,
                                      message => Debug.LogWarning("VRProp: " + message, this));
        }

        private void LateUpdate()
        {
            if (binding != null) binding.Update(source, Time.deltaTime);
        }
    }
}
