using UnityEngine;
using VRProp.Frames;

namespace VRProp.Unity
{
    /// <summary>
    /// A component that gives VRPropTracker its RGB-D frames (a camera plug-in, a recorded sequence).
    /// Implement Open to return the IFrameSource; the tracker opens it once, in its OnEnable.
    /// </summary>
    public abstract class VRPropFrameSource : MonoBehaviour
    {
        /// <summary>Opens the frames; an exception names what is wrong (the tracker logs it).</summary>
        public abstract IFrameSource Open();

        /// <summary>The prop bundles the source knows of (a sequence names its props); null: none.</summary>
        public virtual string[] BundlePaths { get { return null; } }
    }
}
