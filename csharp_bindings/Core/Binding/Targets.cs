using VRProp.Protocol;

namespace VRProp.Binding
{
    /// <summary>
    /// What an engine implements to be moved by a PropBinding (Unity: a Transform under an anchor).
    /// Called on the thread that calls PropBinding.Update, never from a network or tracker thread.
    /// </summary>
    public interface IPoseTarget
    {
        /// <summary>
        /// The prop's pose in Unity's axes (CoordinateConversion), relative to the frame the state
        /// was measured in: the board for Frame.World, the camera for Frame.Camera.
        /// </summary>
        void SetPose(Frame frame, Vec3 position, Quat rotation, bool applyPosition, bool applyRotation);

        /// <summary>1: shown; 0: hidden; in between: fading out while lost.</summary>
        void SetOpacity(float opacity);
    }

    /// <summary>What an engine implements to receive blend-shape weights (Unity: a SkinnedMeshRenderer).</summary>
    public interface IBlendShapeTarget
    {
        /// <summary>The index of the engine's blend shape of this name, or -1 when the mesh has none.</summary>
        int BlendShapeIndex(string name);

        /// <summary>Sets one blend shape, in Unity's units: 0-100.</summary>
        void SetBlendShapeWeight(int index, float weight);
    }
}
