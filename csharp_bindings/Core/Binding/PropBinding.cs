using System;
using System.Collections.Generic;
using VRProp.Protocol;

namespace VRProp.Binding
{
    /// <summary>What a bound object shows while its prop is not tracked.</summary>
    public enum LostBehaviour
    {
        /// <summary>Stay where the prop was last seen.</summary>
        Hold,
        /// <summary>Disappear at once.</summary>
        Hide,
        /// <summary>Fade out over FadeSeconds, holding the last pose.</summary>
        Fade,
    }

    public sealed class PropBindingOptions
    {
        public bool ApplyPosition = true;
        public bool ApplyRotation = true;
        public bool ApplyWeights = true;
        /// <summary>Time constant of exponential smoothing of pose and weights, seconds; 0: none (the tracker may smooth already).</summary>
        public float SmoothingSeconds = 0;
        public LostBehaviour WhenLost = LostBehaviour.Hold;
        /// <summary>How long LostBehaviour.Fade takes to reach invisible.</summary>
        public float FadeSeconds = 0.5f;
        /// <summary>No new state for this long counts as lost (a publisher that stopped sends nothing more).</summary>
        public float StaleSeconds = 0.5f;
    }

    /// <summary>Where a binding stands after an Update.</summary>
    public enum BindingStatus
    {
        /// <summary>No state of the prop has arrived yet.</summary>
        NeverSeen,
        /// <summary>A fresh tracked or predicted state was applied.</summary>
        Following,
        /// <summary>Lost, or no new state for StaleSeconds: the LostBehaviour applies.</summary>
        Lost,
    }

    /// <summary>
    /// Applies one prop's states to an engine object: pose through IPoseTarget, weights 0-1 to the
    /// engine's blend shapes (0-100) matched by name (the bundle's blend_shapes order is the order
    /// of a PropState's weights). Engine-agnostic, so it is tested without an engine; call Update
    /// once a frame on the engine's main thread. Update allocates nothing.
    /// </summary>
    public sealed class PropBinding
    {
        private const float EngineWeightScale = 100;  // Unity's blend-shape weights run 0-100

        private readonly string propId;
        private readonly string[] blendShapeNames;
        private readonly IPoseTarget pose;
        private readonly IBlendShapeTarget shapes;
        private readonly PropBindingOptions options;
        private readonly int[] engineIndex;
        private readonly float[] weights;
        private Vec3 position;
        private Quat rotation;
        private Frame frame;
        private bool haveOutput;
        private ulong lastCaptureNs;
        private float secondsSinceNewState;
        private float opacity = 1;

        /// <param name="propId">the prop's id (its bundle's name)</param>
        /// <param name="blendShapeNames">the bundle's blend_shapes, in order</param>
        /// <param name="pose">moved by the pose; null: the pose is not applied</param>
        /// <param name="shapes">receives weights; null: weights are not applied</param>
        /// <param name="options">what to apply, smoothing, what to do when lost; null: the defaults</param>
        /// <param name="warn">told once about each blend shape the engine's mesh lacks</param>
        public PropBinding(string propId, IList<string> blendShapeNames, IPoseTarget pose, IBlendShapeTarget shapes,
                           PropBindingOptions options = null, Action<string> warn = null)
        {
            if (string.IsNullOrEmpty(propId)) throw new ArgumentException("a prop id is needed", "propId");
            this.propId = propId;
            this.blendShapeNames = blendShapeNames == null ? new string[0] : new List<string>(blendShapeNames).ToArray();
            this.pose = pose;
            this.shapes = shapes;
            this.options = options ?? new PropBindingOptions();
            weights = new float[this.blendShapeNames.Length];
            engineIndex = ResolveBlendShapes(warn);
        }

        public string PropId { get { return propId; } }
        public BindingStatus Status { get; private set; }
        /// <summary>The bundle's blend shapes the engine's mesh lacks (their weights are skipped).</summary>
        public int MissingBlendShapes { get; private set; }
        /// <summary>The last applied opacity (1 while following).</summary>
        public float Opacity { get { return opacity; } }

        private int[] ResolveBlendShapes(Action<string> warn)
        {
            var index = new int[blendShapeNames.Length];
            for (int i = 0; i < index.Length; i++)
            {
                index[i] = shapes == null ? -1 : shapes.BlendShapeIndex(blendShapeNames[i]);
                if (index[i] >= 0 || shapes == null) continue;
                MissingBlendShapes++;
                if (warn != null) warn("prop " + propId + ": the mesh has no blend shape '" + blendShapeNames[i] + "'; its weight is not applied");
            }
            return index;
        }

        /// <summary>Reads the prop's newest state from `source` and applies it; deltaSeconds is the frame's duration.</summary>
        public BindingStatus Update(IPropStateSource source, float deltaSeconds)
        {
            PropState state = null;
            bool have = source != null && source.TryGetLatest(propId, out state) && state != null;
            if (have && state.CaptureTimeNs != lastCaptureNs)
            {
                lastCaptureNs = state.CaptureTimeNs;
                secondsSinceNewState = 0;
            }
            else secondsSinceNewState += Math.Max(0, deltaSeconds);

            bool following = have && state.TrackingState != TrackingState.Lost && secondsSinceNewState <= options.StaleSeconds;
            if (following) Follow(state, deltaSeconds);
            else if (haveOutput) WhileLost(deltaSeconds);
            Status = following ? BindingStatus.Following : haveOutput || have ? BindingStatus.Lost : BindingStatus.NeverSeen;
            return Status;
        }

        private void Follow(PropState state, float deltaSeconds)
        {
            Vec3 p = CoordinateConversion.ToUnity(state.Frame, state.Position);
            Quat q = CoordinateConversion.ToUnity(state.Frame, state.Orientation);
            // After a loss, or on a change of frame, the object jumps to the prop rather than gliding.
            float alpha = !haveOutput || opacity < 1 || state.Frame != frame ? 1 : SmoothingStep(deltaSeconds);
            position = Lerp(position, p, alpha);
            rotation = Nlerp(rotation, q, alpha);
            frame = state.Frame;
            int n = Math.Min(weights.Length, state.Weights == null ? 0 : state.Weights.Length);
            for (int i = 0; i < n; i++) weights[i] += alpha * (Clamp01(state.Weights[i]) - weights[i]);
            haveOutput = true;
            Apply(1);
        }

        private void WhileLost(float deltaSeconds)
        {
            switch (options.WhenLost)
            {
                case LostBehaviour.Hide: Apply(0); break;
                case LostBehaviour.Fade:
                    Apply(options.FadeSeconds <= 0 ? 0 : Math.Max(0, opacity - Math.Max(0, deltaSeconds) / options.FadeSeconds));
                    break;
                default: Apply(1); break;
            }
        }

        private void Apply(float newOpacity)
        {
            if (pose != null)
            {
                pose.SetPose(frame, position, rotation, options.ApplyPosition, options.ApplyRotation);
                if (newOpacity != opacity || Status == BindingStatus.NeverSeen) pose.SetOpacity(newOpacity);
            }
            opacity = newOpacity;
            if (!options.ApplyWeights || shapes == null) return;
            for (int i = 0; i < weights.Length; i++)
                if (engineIndex[i] >= 0) shapes.SetBlendShapeWeight(engineIndex[i], weights[i] * EngineWeightScale);
        }

        private float SmoothingStep(float deltaSeconds)
        {
            if (options.SmoothingSeconds <= 0) return 1;
            return (float)(1 - Math.Exp(-Math.Max(0, deltaSeconds) / options.SmoothingSeconds));
        }

        private static float Clamp01(float x) { return x < 0 ? 0 : x > 1 ? 1 : x; }

        private static Vec3 Lerp(Vec3 a, Vec3 b, float t)
        {
            return new Vec3(a.X + t * (b.X - a.X), a.Y + t * (b.Y - a.Y), a.Z + t * (b.Z - a.Z));
        }

        // Normalised linear interpolation on the shorter arc: close to slerp for one frame's turn.
        private static Quat Nlerp(Quat a, Quat b, float t)
        {
            float dot = a.X * b.X + a.Y * b.Y + a.Z * b.Z + a.W * b.W;
            float s = dot < 0 ? -1 : 1;
            float x = a.X + t * (s * b.X - a.X), y = a.Y + t * (s * b.Y - a.Y), z = a.Z + t * (s * b.Z - a.Z), w = a.W + t * (s * b.W - a.W);
            float n = (float)Math.Sqrt(x * x + y * y + z * z + w * w);
            return n > 0 ? new Quat(x / n, y / n, z / n, w / n) : b;
        }
    }
}
