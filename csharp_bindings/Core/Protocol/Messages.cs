namespace VRProp.Protocol
{
    /// <summary>Coordinate frame of a pose (protocol/README.md §4).</summary>
    public enum Frame : byte
    {
        /// <summary>OpenCV camera frame: x right, y down, z forward.</summary>
        Camera = 0,
        /// <summary>ArUco board frame, origin at the board centre.</summary>
        World = 1,
    }

    public enum TrackingState : byte { Lost = 0, Tracking = 1, Predicted = 2 }

    public enum MessageType : ushort { PropState = 1, FrameBundle = 2, CameraPose = 3 }

    /// <summary>A position in metres.</summary>
    public struct Vec3
    {
        public float X, Y, Z;
        public Vec3(float x, float y, float z) { X = x; Y = y; Z = z; }
    }

    /// <summary>A unit quaternion, x y z w.</summary>
    public struct Quat
    {
        public float X, Y, Z, W;
        public Quat(float x, float y, float z, float w) { X = x; Y = y; Z = z; W = w; }
    }

    /// <summary>One prop's pose and blend-shape weights for one camera frame.</summary>
    public sealed class PropState
    {
        public string PropId;
        public ulong Sequence;
        public ulong CaptureTimeNs;
        public ulong PublishTimeNs;
        public Vec3 Position;
        public Quat Orientation;
        public float Confidence;
        public Frame Frame;
        public TrackingState TrackingState;
        /// <summary>Blend-shape weights 0-1, in the order of the prop bundle's blend_shapes.</summary>
        public float[] Weights;
    }

    /// <summary>The camera's pose in the world frame (T_world_camera).</summary>
    public sealed class CameraPose
    {
        public ulong Sequence;
        public ulong CaptureTimeNs;
        public ulong PublishTimeNs;
        public Vec3 Position;
        public Quat Orientation;
        public float Confidence;
        public TrackingState TrackingState;
    }

    /// <summary>One decoded message: a PropState (one record), a FrameBundle (records) or a CameraPose.</summary>
    public sealed class Message
    {
        public MessageType Type;
        public byte VersionMinor;
        /// <summary>The prop records: one for PropState, any number for FrameBundle, none for CameraPose.</summary>
        public PropState[] Records;
        /// <summary>Set for CameraPose messages only.</summary>
        public CameraPose Camera;
    }
}
