using UnityEngine;
using VRProp.Frames;
using VRProp.Tracking;

namespace VRProp.Unity
{
    /// <summary>
    /// Frames of a recorded sequence (the format vrprop synth sequence and make demo write), paced by
    /// their timestamps like a camera: for trying the in-process tracker without hardware.
    /// </summary>
    [AddComponentMenu("VRProp/VRProp Sequence Source")]
    public sealed class VRPropSequenceSource : VRPropFrameSource
    {
        [Tooltip("The sequence folder (holding sequence.json): absolute, or relative to StreamingAssets.")]
        public string sequenceFolder = "VRProp/sequence";
        [Tooltip("Hand frames over when their timestamps say; off: one frame every Update.")]
        public bool realtime = true;
        [Tooltip("Start again after the last frame.")]
        public bool loop = true;

        private SequenceFrameSource opened;

        /// <summary>The folder the sequence is read from.</summary>
        public string ResolvedFolder { get { return VRPropPaths.Resolve(sequenceFolder); } }

        public override IFrameSource Open()
        {
            opened = new SequenceFrameSource(ResolvedFolder, realtime, loop);
            return opened;
        }

        public override string[] BundlePaths { get { return opened == null ? null : opened.BundlePaths; } }

        /// <summary>The sequence's ArUco board (the world frame), once opened.</summary>
        public BoardOptions Board { get { return opened == null ? null : opened.Board; } }

        /// <summary>Frames skipped because a file could not be read.</summary>
        public long BadFrames { get { return opened == null ? 0 : opened.BadFrames; } }
    }
}
