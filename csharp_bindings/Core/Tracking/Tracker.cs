using System;
using System.Runtime.InteropServices;
using VRProp.Frames;
using VRProp.Native;
using VRProp.Protocol;

namespace VRProp.Tracking
{
    /// <summary>
    /// The native tracker: RGB-D frames in, each prop's pose and blend-shape weights out (world frame
    /// with a board, else the camera's). Frames are read where they lie (managed arrays are pinned
    /// for the call; native pointers are passed through) and never kept. Every failure is a
    /// VRPropException with the native status and message; a refused frame changes nothing.
    /// Call from one thread at a time (in async mode the tracking itself runs on a native worker).
    /// </summary>
    public sealed class Tracker : IDisposable
    {
        private readonly TrackerHandle handle;
        private readonly Intrinsics intrinsics;
        private readonly string[] propIds;
        private readonly float[] weightScratch = new float[VRP_MAX_WEIGHTS];
        private readonly float[] headsetScratch = new float[7];

        private const int VRP_MAX_WEIGHTS = 64;

        public Tracker(TrackerOptions options)
        {
            if (options == null) throw new ArgumentNullException("options");
            if (options.BundlePaths == null || options.BundlePaths.Length == 0)
                throw new ArgumentException("TrackerOptions.BundlePaths: at least one prop bundle folder", "options");
            intrinsics = options.Intrinsics;
            NativeLibrary.EnsureCompatible();   // before any struct of the library's is written into ours
            handle = Create(options);
            uint count;
            NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_prop_count(handle, out count));
            propIds = new string[count];
            for (int i = 0; i < count; i++) propIds[i] = GetResult(i).PropId;
        }

        /// <summary>The props, in the order of TrackerOptions.BundlePaths.</summary>
        public int PropCount { get { return propIds.Length; } }
        public string PropId(int index) { return propIds[index]; }

        private static TrackerHandle Create(TrackerOptions o)
        {
            var n = new TrackerNative.vrp_tracker_options();
            TrackerNative.Defaults(ref n);
            n.intrinsics = new TrackerNative.vrp_intrinsics
            {
                fx = o.Intrinsics.Fx, fy = o.Intrinsics.Fy, cx = o.Intrinsics.Cx, cy = o.Intrinsics.Cy,
                width = checked((uint)o.Intrinsics.Width), height = checked((uint)o.Intrinsics.Height)
            };
            n.intra_op_threads = checked((uint)o.IntraOpThreads);
            n.prop_threads = checked((uint)o.PropThreads);
            n.refine = o.Refine ? 1 : 0;
            n.refine_flip_search = o.FlipSearch ? 1 : 0;
            n.smoothing_window = checked((uint)o.SmoothingWindow);
            n.one_euro = o.OneEuro ? 1 : 0;
            n.one_euro_min_cutoff_hz = o.OneEuroMinCutoffHz;
            n.one_euro_beta = o.OneEuroBeta;
            n.one_euro_derivative_cutoff_hz = o.OneEuroDerivativeCutoffHz;
            n.predict_frames = checked((uint)o.PredictFrames);
            n.async_mode = o.AsyncMode ? 1 : 0;
            n.headset_to_camera = NativePose(o.HeadsetToCamera);
            // The paths and the board are read at create, not kept: freed right after.
            var paths = new IntPtr[o.BundlePaths.Length];
            IntPtr pathArray = IntPtr.Zero, board = IntPtr.Zero, dictionary = IntPtr.Zero;
            try
            {
                for (int i = 0; i < paths.Length; i++) paths[i] = NativeMethods.AllocUtf8(o.BundlePaths[i]);
                pathArray = Marshal.AllocHGlobal(IntPtr.Size * paths.Length);
                Marshal.Copy(paths, 0, pathArray, paths.Length);
                n.bundle_paths = pathArray;
                n.bundle_count = (uint)paths.Length;
                if (o.Board != null)
                {
                    var b = new TrackerNative.vrp_board_options();
                    TrackerNative.Defaults(ref b);
                    dictionary = NativeMethods.AllocUtf8(o.Board.Dictionary);
                    b.dictionary = dictionary;
                    b.markers_x = checked((uint)o.Board.MarkersX);
                    b.markers_y = checked((uint)o.Board.MarkersY);
                    b.marker_length_m = o.Board.MarkerLengthM;
                    b.marker_separation_m = o.Board.MarkerSeparationM;
                    b.first_marker_id = checked((uint)o.Board.FirstMarkerId);
                    b.min_markers = checked((uint)o.Board.MinMarkers);
                    b.max_reprojection_px = o.Board.MaxReprojectionPx;
                    b.white_balance = o.Board.WhiteBalance ? 1 : 0;
                    board = Marshal.AllocHGlobal(Marshal.SizeOf(typeof(TrackerNative.vrp_board_options)));
                    Marshal.StructureToPtr(b, board, false);
                    n.board = board;
                }
                TrackerHandle h;
                int status = TrackerNative.vrp_tracker_create(ref n, out h);
                if (status != 0)
                {
                    h.Dispose();
                    NativeLibrary.VerifySuccess(status);
                }
                return h;
            }
            finally
            {
                foreach (IntPtr p in paths) if (p != IntPtr.Zero) Marshal.FreeHGlobal(p);
                if (pathArray != IntPtr.Zero) Marshal.FreeHGlobal(pathArray);
                if (board != IntPtr.Zero) Marshal.FreeHGlobal(board);
                if (dictionary != IntPtr.Zero) Marshal.FreeHGlobal(dictionary);
            }
        }

        /// <summary>A frame of 16-bit depth (metres = value x depthScale; RealSense: 0.001) from managed arrays.</summary>
        public void ProcessFrame(byte[] color, PixelFormat format, ushort[] depth, float depthScale, ulong captureTimeNs,
                                 int colorStride = 0)
        {
            CheckArrays(color, format, colorStride, depth == null ? -1 : depth.Length);
            ProcessPinned(color, format, colorStride, depth, DepthFormat.U16, depthScale, captureTimeNs);
        }

        /// <summary>A frame of float depth in metres (0 or NaN: no measurement) from managed arrays.</summary>
        public void ProcessFrame(byte[] color, PixelFormat format, float[] depthMetres, ulong captureTimeNs, int colorStride = 0)
        {
            CheckArrays(color, format, colorStride, depthMetres == null ? -1 : depthMetres.Length);
            ProcessPinned(color, format, colorStride, depthMetres, DepthFormat.F32, 1.0f, captureTimeNs);
        }

        private static TrackerNative.vrp_pose NativePose(Pose p)
        {
            return new TrackerNative.vrp_pose
            {
                px = p.Position.X, py = p.Position.Y, pz = p.Position.Z,
                qx = p.Orientation.X, qy = p.Orientation.Y, qz = p.Orientation.Z, qw = p.Orientation.W
            };
        }

        /// <summary>
        /// A frame in native memory (a camera SDK's buffers), without a copy. Strides in bytes; 0: tightly
        /// packed. headsetPose: T_world_headset at capture, which then gives the camera's pose (with
        /// TrackerOptions.HeadsetToCamera) instead of the board; non-finite or not unit: VRP_ERROR_BAD_FRAME.
        /// </summary>
        public void ProcessFrame(IntPtr color, PixelFormat format, int colorStride, IntPtr depth, DepthFormat depthFormat,
                                 int depthStride, float depthScale, ulong captureTimeNs, Pose? headsetPose = null)
        {
            var f = new TrackerNative.vrp_rgbd_frame
            {
                size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_rgbd_frame)),
                width = (uint)intrinsics.Width, height = (uint)intrinsics.Height,
                color = color, color_format = (int)format, color_stride = checked((uint)colorStride),
                depth = depth, depth_format = (int)depthFormat, depth_stride = checked((uint)depthStride),
                depth_scale = depthScale, capture_time_ns = captureTimeNs
            };
            if (!headsetPose.HasValue)
            {
                NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_process_frame(handle, ref f));
                return;
            }
            Pose h = headsetPose.Value;
            headsetScratch[0] = h.Position.X; headsetScratch[1] = h.Position.Y; headsetScratch[2] = h.Position.Z;
            headsetScratch[3] = h.Orientation.X; headsetScratch[4] = h.Orientation.Y; headsetScratch[5] = h.Orientation.Z;
            headsetScratch[6] = h.Orientation.W;
            GCHandle pin = GCHandle.Alloc(headsetScratch, GCHandleType.Pinned);  // vrp_pose is 7 floats
            try
            {
                f.headset_pose = pin.AddrOfPinnedObject();
                NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_process_frame(handle, ref f));
            }
            finally
            {
                pin.Free();
            }
        }

        /// <summary>A frame from an IFrameSource (a camera, a recorded sequence), without a copy.</summary>
        public void ProcessFrame(RgbdFrame frame)
        {
            ProcessFrame(frame.Color, frame.ColorFormat, frame.ColorStride, frame.Depth, frame.DepthFormat, frame.DepthStride,
                         frame.DepthScale, frame.CaptureTimeNs, frame.HeadsetPose);
        }

        private void ProcessPinned(byte[] color, PixelFormat format, int colorStride, Array depth, DepthFormat depthFormat,
                                   float depthScale, ulong captureTimeNs)
        {
            GCHandle c = GCHandle.Alloc(color, GCHandleType.Pinned), d = GCHandle.Alloc(depth, GCHandleType.Pinned);
            try
            {
                ProcessFrame(c.AddrOfPinnedObject(), format, colorStride, d.AddrOfPinnedObject(), depthFormat, 0, depthScale,
                             captureTimeNs);
            }
            finally
            {
                c.Free();
                d.Free();
            }
        }

        // Native code reads width x height pixels: arrays too short for that are refused here, before it can.
        private void CheckArrays(byte[] color, PixelFormat format, int colorStride, int depthLength)
        {
            if (color == null) throw new ArgumentNullException("color");
            if (depthLength < 0) throw new ArgumentNullException("depth");
            int channels = format == PixelFormat.Rgba8 || format == PixelFormat.Bgra8 ? 4 : 3;
            long row = (long)intrinsics.Width * channels, stride = colorStride == 0 ? row : colorStride;
            if (stride < row) throw new ArgumentException("colorStride " + colorStride + " is shorter than a row (" + row + " bytes)");
            long need = stride * (intrinsics.Height - 1) + row;
            if (color.LongLength < need)
                throw new ArgumentException("color holds " + color.LongLength + " bytes; a " + intrinsics.Width + "x" +
                                            intrinsics.Height + " " + format + " frame needs " + need);
            long pixels = (long)intrinsics.Width * intrinsics.Height;
            if (depthLength < pixels)
                throw new ArgumentException("depth holds " + depthLength + " values; the frame has " + pixels + " pixels");
        }

        /// <summary>The last frame's state of a prop (a new object; see the overload to reuse one).</summary>
        public PropState GetResult(int index)
        {
            var s = new PropState();
            GetResult(index, s);
            return s;
        }

        /// <summary>The last frame's state of a prop, written into `into` (its Weights array is reused when its length fits).</summary>
        public void GetResult(int index, PropState into)
        {
            if (into == null) throw new ArgumentNullException("into");
            GCHandle w = GCHandle.Alloc(weightScratch, GCHandleType.Pinned);
            try
            {
                var s = new TrackerNative.vrp_prop_state
                {
                    size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_prop_state)),
                    weights = w.AddrOfPinnedObject(), weight_capacity = (uint)weightScratch.Length
                };
                NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_get_result(handle, checked((uint)index), ref s));
                int len = Array.IndexOf(s.prop_id, (byte)0);
                into.PropId = System.Text.Encoding.UTF8.GetString(s.prop_id, 0, len < 0 ? s.prop_id.Length : len);
                into.Frame = (Frame)s.frame;
                into.TrackingState = (TrackingState)s.tracking_state;
                into.CaptureTimeNs = s.capture_time_ns;
                into.Position = new Vec3(s.position[0], s.position[1], s.position[2]);
                into.Orientation = new Quat(s.orientation[0], s.orientation[1], s.orientation[2], s.orientation[3]);
                into.Confidence = s.confidence;
                if (into.Weights == null || into.Weights.Length != s.weight_count) into.Weights = new float[s.weight_count];
                Array.Copy(weightScratch, into.Weights, (int)s.weight_count);
            }
            finally
            {
                w.Free();
            }
        }

        public StageTimings GetTimings(int index)
        {
            var t = new TrackerNative.vrp_tracker_timings { size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_tracker_timings)) };
            NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_get_timings(handle, checked((uint)index), ref t));
            return new StageTimings
            {
                SegmentMs = t.segment_us / 1000, CropMs = t.crop_us / 1000, NetworkMs = t.network_us / 1000,
                PositionMs = t.position_us / 1000, RefineMs = t.refine_us / 1000, AgreementMs = t.agreement_us / 1000,
                TotalMs = t.total_us / 1000
            };
        }

        public Detection GetDetection(int index)
        {
            var d = new TrackerNative.vrp_prop_detection { size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_prop_detection)) };
            NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_get_detection(handle, checked((uint)index), ref d));
            return new Detection
            {
                SegmentedPixels = (int)d.segmented_pixels, BoxU0 = d.bbox[0], BoxV0 = d.bbox[1], BoxU1 = d.bbox[2], BoxV1 = d.bbox[3],
                Refined = d.refined != 0, ResidualM = d.residual_m, DepthPoints = (int)d.depth_points, Candidates = (int)d.candidates
            };
        }

        /// <summary>The camera's pose in the world frame (a tracker with a board): Lost, the last pose kept, when the board was not seen.</summary>
        public CameraPose GetCameraPose()
        {
            var p = new TrackerNative.vrp_camera_pose { size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_camera_pose)) };
            NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_get_camera_pose(handle, ref p));
            return new CameraPose
            {
                TrackingState = (TrackingState)p.tracking_state, CaptureTimeNs = p.capture_time_ns,
                Position = new Vec3(p.position[0], p.position[1], p.position[2]),
                Orientation = new Quat(p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3]),
                Confidence = p.confidence
            };
        }

        public TrackerCounts Counts
        {
            get
            {
                var c = new TrackerNative.vrp_tracker_counts { size = (uint)Marshal.SizeOf(typeof(TrackerNative.vrp_tracker_counts)) };
                NativeLibrary.VerifySuccess(TrackerNative.vrp_tracker_get_counts(handle, ref c));
                return new TrackerCounts
                {
                    Processed = c.processed, Dropped = c.dropped, Bad = c.bad, PublishErrors = c.publish_errors,
                    WorkerErrors = c.worker_errors
                };
            }
        }

        public void Dispose() { handle.Dispose(); }
    }
}
