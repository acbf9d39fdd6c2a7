using System;
using VRProp.Tracking;

namespace VRProp.Frames
{
    /// <summary>
    /// One RGB-D frame where it lies in memory (a camera SDK's buffers, or pinned arrays), valid until
    /// the source's next TryGetFrame. Depth is registered to the colour image (same pixels).
    /// </summary>
    public struct RgbdFrame
    {
        public IntPtr Color;
        public PixelFormat ColorFormat;
        /// <summary>Bytes per colour row; 0: tightly packed.</summary>
        public int ColorStride;
        public IntPtr Depth;
        public DepthFormat DepthFormat;
        /// <summary>Bytes per depth row; 0: tightly packed.</summary>
        public int DepthStride;
        /// <summary>Metres per depth unit for DepthFormat.U16 (RealSense: 0.001).</summary>
        public float DepthScale;
        /// <summary>When the frame was captured, ns since the Unix epoch (subscribers measure latency from it).</summary>
        public ulong CaptureTimeNs;
        /// <summary>T_world_headset at capture, from the headset's own tracking; it then gives the camera's pose instead of the board.</summary>
        public Pose? HeadsetPose;
    }

    /// <summary>Where an in-process tracker's frames come from: a live camera, a recorded sequence.</summary>
    public interface IFrameSource : IDisposable
    {
        /// <summary>The colour camera's intrinsics; every frame has its width and height.</summary>
        Intrinsics Intrinsics { get; }

        /// <summary>The next frame if one is ready (never blocks); false when none is.</summary>
        bool TryGetFrame(out RgbdFrame frame);
    }
}
