using System;
using System.Runtime.InteropServices;

namespace VRProp.Native
{
    /// <summary>The tracker's part of vrprop.h: structs laid out as the header's, and the functions.</summary>
    internal static class TrackerNative
    {
        private const string Lib = NativeMethods.LibraryName;

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_intrinsics
        {
            public double fx, fy, cx, cy;
            public uint width, height;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_board_options
        {
            public uint size;
            public IntPtr dictionary;
            public uint markers_x, markers_y;
            public float marker_length_m, marker_separation_m;
            public uint first_marker_id, min_markers;
            public float max_reprojection_px;
            public int white_balance;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_tracker_options
        {
            public uint size;
            public uint api_version;
            public vrp_intrinsics intrinsics;
            public IntPtr bundle_paths;
            public uint bundle_count;
            public uint intra_op_threads;
            public int refine;
            public int refine_flip_search;
            public float refine_flip_cost_m;
            public float roi_margin;
            public uint roi_pad;
            public IntPtr board;
            public uint smoothing_window;
            public int one_euro;
            public float one_euro_min_cutoff_hz, one_euro_beta, one_euro_derivative_cutoff_hz;
            public uint predict_frames;
            public int async_mode;
            public IntPtr publisher;
            public vrp_pose headset_to_camera;
            public uint prop_threads;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_pose
        {
            public float px, py, pz;        // position[3]
            public float qx, qy, qz, qw;    // orientation[4]
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_rgbd_frame
        {
            public uint size;
            public uint width, height;
            public IntPtr color;
            public int color_format;
            public uint color_stride;
            public IntPtr depth;
            public int depth_format;
            public uint depth_stride;
            public float depth_scale;
            public ulong capture_time_ns;
            public IntPtr headset_pose;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_prop_state
        {
            public uint size;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 65)] public byte[] prop_id;
            public int frame;
            public int tracking_state;
            public ulong sequence, capture_time_ns, publish_time_ns;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] position;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] orientation;
            public float confidence;
            public IntPtr weights;
            public uint weight_capacity, weight_count;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_tracker_timings
        {
            public uint size;
            public float segment_us, crop_us, network_us, position_us, refine_us, total_us, agreement_us;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_prop_detection
        {
            public uint size;
            public uint segmented_pixels;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public int[] bbox;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 2)] public float[] centroid;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public int[] crop;
            public int refined;
            public float residual_m;
            public uint depth_points;
            public uint candidates;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_camera_pose
        {
            public uint size;
            public int tracking_state;
            public ulong sequence, capture_time_ns, publish_time_ns;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] position;
            [MarshalAs(UnmanagedType.ByValArray, SizeConst = 4)] public float[] orientation;
            public float confidence;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_localisation_info
        {
            public uint size;
            public int found;
            public uint markers;
            public float reprojection_px, localisation_us;
            public float white_balance_r, white_balance_g, white_balance_b;
            public uint white_samples;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_tracker_counts
        {
            public uint size;
            public ulong processed, dropped, bad, publish_errors, worker_errors;
        }

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_options_init(ref vrp_tracker_options options, uint size);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_board_options_init(ref vrp_board_options options, uint size);

        // The same two into raw memory: NativeLibrary.EnsureCompatible reads the size they write.
        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl, EntryPoint = "vrp_tracker_options_init")]
        internal static extern int vrp_tracker_options_init_raw(IntPtr options, uint size);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl, EntryPoint = "vrp_board_options_init")]
        internal static extern int vrp_board_options_init_raw(IntPtr options, uint size);

        // The defaults for these bindings' version of each struct.
        internal static void Defaults(ref vrp_tracker_options o)
        {
            NativeLibrary.VerifySuccess(vrp_tracker_options_init(ref o, (uint)Marshal.SizeOf(typeof(vrp_tracker_options))));
        }

        internal static void Defaults(ref vrp_board_options o)
        {
            NativeLibrary.VerifySuccess(vrp_board_options_init(ref o, (uint)Marshal.SizeOf(typeof(vrp_board_options))));
        }

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_create(ref vrp_tracker_options options, out VRProp.Tracking.TrackerHandle tracker);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_destroy(IntPtr tracker);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_process_frame(VRProp.Tracking.TrackerHandle tracker, ref vrp_rgbd_frame frame);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_prop_count(VRProp.Tracking.TrackerHandle tracker, out uint count);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_result(VRProp.Tracking.TrackerHandle tracker, uint index, ref vrp_prop_state state);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_timings(VRProp.Tracking.TrackerHandle tracker, uint index, ref vrp_tracker_timings timings);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_detection(VRProp.Tracking.TrackerHandle tracker, uint index, ref vrp_prop_detection detection);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_camera_pose(VRProp.Tracking.TrackerHandle tracker, ref vrp_camera_pose pose);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_localisation(VRProp.Tracking.TrackerHandle tracker, ref vrp_localisation_info info);

        [DllImport(Lib, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_tracker_get_counts(VRProp.Tracking.TrackerHandle tracker, ref vrp_tracker_counts counts);
    }
}
