using VRProp.Protocol;

namespace VRProp.Tracking
{
    /// <summary>Colour layouts a frame may come in (vrp_pixel_format).</summary>
    public enum PixelFormat { Rgb8 = 0, Bgr8 = 1, Rgba8 = 2, Bgra8 = 3 }

    /// <summary>Depth layouts (vrp_depth_format): 16-bit units of a depth scale, or float metres.</summary>
    public enum DepthFormat { U16 = 0, F32 = 1 }

    /// <summary>Pinhole intrinsics of the colour camera (OpenCV convention); depth registered to it.</summary>
    public struct Intrinsics
    {
        public double Fx, Fy, Cx, Cy;
        public int Width, Height;

        public Intrinsics(double fx, double fy, double cx, double cy, int width, int height)
        {
            Fx = fx; Fy = fy; Cx = cx; Cy = cy; Width = width; Height = height;
        }

        /// <summary>Intel RealSense D435 colour at 848x480: what the bundled models were trained for.</summary>
        public static Intrinsics D435 { get { return new Intrinsics(622.084, 622.154, 426.034, 245.07, 848, 480); } }
    }

    /// <summary>A rigid transform: position in metres, orientation a unit quaternion.</summary>
    public struct Pose
    {
        public Vec3 Position;
        public Quat Orientation;

        public Pose(Vec3 position, Quat orientation) { Position = position; Orientation = orientation; }

        public static Pose Identity { get { return new Pose(new Vec3(0, 0, 0), new Quat(0, 0, 0, 1)); } }
    }

    /// <summary>The ArUco board that gives the world frame (vrp_board_options; defaults as the library's).</summary>
    public sealed class BoardOptions
    {
        public string Dictionary = "DICT_4X4_50";
        public int MarkersX = 5, MarkersY = 7;
        public float MarkerLengthM = 0.04f, MarkerSeparationM = 0.01f;
        public int FirstMarkerId = 0;
        /// <summary>Fewer markers seen: the camera is lost for the frame.</summary>
        public int MinMarkers = 2;
        /// <summary>An RMS reprojection error above this rejects the frame's pose, pixels.</summary>
        public float MaxReprojectionPx = 2.0f;
        /// <summary>The board's white paper makes the colours neutral before segmentation (a camera's white balance drifting).</summary>
        public bool WhiteBalance = true;
    }

    /// <summary>What a Tracker is made with (vrp_tracker_options); every field has the library's default.</summary>
    public sealed class TrackerOptions
    {
        public Intrinsics Intrinsics = Intrinsics.D435;
        /// <summary>Prop bundle folders (prop.json, mesh.glb, model.onnx); results come in this order.</summary>
        public string[] BundlePaths = new string[0];
        /// <summary>ONNX Runtime threads per prop.</summary>
        public int IntraOpThreads = 1;
        /// <summary>Threads a frame's props are tracked on, the calling one included (each prop's results do not depend on it).</summary>
        public int PropThreads = 1;
        /// <summary>Fit the pose to the depth.</summary>
        public bool Refine = true;
        /// <summary>Also try the quarter and half turns the network confuses.</summary>
        public bool FlipSearch = true;
        /// <summary>The board that gives the world frame; null: camera-frame poses only.</summary>
        public BoardOptions Board;
        /// <summary>Measured frames averaged: 1 none, 3 the paper's (current and previous two).</summary>
        public int SmoothingWindow = 1;
        /// <summary>A One-Euro filter instead of the window.</summary>
        public bool OneEuro;
        public float OneEuroMinCutoffHz = 1.0f, OneEuroBeta = 0.5f, OneEuroDerivativeCutoffHz = 1.0f;
        /// <summary>Frames a prop not found is reported Predicted (its last state held) before it is Lost.</summary>
        public int PredictFrames;
        /// <summary>ProcessFrame copies the frame and returns; a native worker tracks the newest.</summary>
        public bool AsyncMode;
        /// <summary>T_headset_camera, the camera's fixed pose on a headset (vrprop calibrate hand-eye), for frames given a headset pose.</summary>
        public Pose HeadsetToCamera = Pose.Identity;
    }

    /// <summary>Milliseconds each stage took on the last frame, for one prop (summed over its candidate regions).</summary>
    public struct StageTimings
    {
        public float SegmentMs, CropMs, NetworkMs, PositionMs, RefineMs, AgreementMs, TotalMs;
    }

    /// <summary>What the tracker saw of one prop in the last frame.</summary>
    public struct Detection
    {
        public int SegmentedPixels;
        /// <summary>u0, v0, u1, v1 (u1, v1 exclusive) of the segmented pixels.</summary>
        public int BoxU0, BoxV0, BoxU1, BoxV1;
        public bool Refined;
        /// <summary>The refinement's cost (capped RMS residual), metres; NaN without one.</summary>
        public float ResidualM;
        public int DepthPoints;
        public int Candidates;
    }

    /// <summary>What became of the frames given to a tracker (vrp_tracker_counts).</summary>
    public struct TrackerCounts
    {
        public ulong Processed, Dropped, Bad, PublishErrors, WorkerErrors;
    }
}
