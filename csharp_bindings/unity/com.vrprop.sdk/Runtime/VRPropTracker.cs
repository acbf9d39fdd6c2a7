using System;
using System.Collections.Generic;
using UnityEngine;
using VRProp.Frames;
using VRProp.Protocol;
using VRProp.Tracking;

namespace VRProp.Unity
{
    /// <summary>
    /// Tracks props in process with the native tracker, on frames from a VRPropFrameSource. In async
    /// mode (the default) Update hands the newest frame to the tracker's native worker and returns at
    /// once, so a slow frame never stalls the game loop; results are those of the last frame tracked.
    /// Opening failures (a bad bundle, the native library missing) are logged once, never thrown.
    /// </summary>
    [AddComponentMenu("VRProp/VRProp Tracker")]
    [DefaultExecutionOrder(ExecutionOrder)]
    [DisallowMultipleComponent]
    public sealed class VRPropTracker : VRPropSource
    {
        [Tooltip("Where frames come from (e.g. a VRPropSequenceSource).")]
        public VRPropFrameSource frameSource;
        [Tooltip("Prop bundle folders (absolute, or relative to StreamingAssets). Empty: the frame source's own props.")]
        public string[] bundles = new string[0];
        [Tooltip("Poses in the world frame of the ArUco board (the frame source's board, else the default board).")]
        public bool useBoard = true;
        [Tooltip("Track on a native worker; Update never waits for a frame to be tracked.")]
        public bool asyncMode = true;
        [Tooltip("Measured frames averaged: 1 none, 3 the paper's smoothing.")]
        [Min(1)] public int smoothingWindow = 3;
        [Tooltip("Frames a prop not found is reported Predicted before it is Lost.")]
        [Min(0)] public int predictFrames = 5;
        [Tooltip("ONNX Runtime threads per prop.")]
        [Min(1)] public int intraOpThreads = 1;
        [Tooltip("Threads a frame's props are tracked on (the same results as one; more is faster with several props).")]
        [Min(1)] public int propThreads = 1;

        private IFrameSource frames;
        private Tracker tracker;
        private PropState[] latest = new PropState[0];
        private readonly Dictionary<string, int> indexOf = new Dictionary<string, int>();

        public bool IsRunning { get { return tracker != null; } }
        /// <summary>What became of the frames handed to the tracker.</summary>
        public TrackerCounts Counts { get { return tracker == null ? default(TrackerCounts) : tracker.Counts; } }
        /// <summary>Per-stage milliseconds of the last frame for a prop, by index (the order of the bundles).</summary>
        public StageTimings Timings(int propIndex) { return tracker == null ? default(StageTimings) : tracker.GetTimings(propIndex); }

        private void OnEnable()
        {
            try
            {
                if (frameSource == null) throw new InvalidOperationException("no frame source is set");
                frames = frameSource.Open();
                tracker = new Tracker(Options(frames.Intrinsics));
                latest = new PropState[tracker.PropCount];
                indexOf.Clear();
                for (int i = 0; i < latest.Length; i++)
                {
                    latest[i] = new PropState();
                    indexOf[tracker.PropId(i)] = i;
                }
                LastError = null;
            }
            catch (Exception e)
            {
                ReportError("the tracker could not start: " + e.Message);
                Close();
            }
        }

        private TrackerOptions Options(Intrinsics intrinsics)
        {
            string[] paths = bundles != null && bundles.Length > 0 ? Array.ConvertAll(bundles, VRPropPaths.Resolve) : frameSource.BundlePaths;
            if (paths == null || paths.Length == 0) throw new InvalidOperationException("no prop bundles: set Bundles, or use a frame source that names its props");
            var sequence = frameSource as VRPropSequenceSource;
            return new TrackerOptions
            {
                Intrinsics = intrinsics, BundlePaths = paths, AsyncMode = asyncMode, SmoothingWindow = smoothingWindow,
                PredictFrames = predictFrames, IntraOpThreads = intraOpThreads, PropThreads = propThreads,
                Board = !useBoard ? null : sequence != null && sequence.Board != null ? sequence.Board : new BoardOptions(),
            };
        }

        private void Update()
        {
            if (tracker == null) return;
            try
            {
                RgbdFrame frame;
                if (frames.TryGetFrame(out frame)) tracker.ProcessFrame(frame);
                for (int i = 0; i < latest.Length; i++) tracker.GetResult(i, latest[i]);
            }
            catch (Exception e)
            {
                ReportError("tracking a frame failed: " + e.Message);  // counted natively; the next frame is tried
            }
        }

        private void OnDisable() { Close(); }

        private void Close()
        {
            if (tracker != null) tracker.Dispose();
            if (frames != null) frames.Dispose();
            tracker = null;
            frames = null;
        }

        public override bool TryGetLatest(string propId, out PropState state)
        {
            int i;
            state = null;
            if (tracker == null || !indexOf.TryGetValue(propId, out i)) return false;
            state = latest[i];
            return true;
        }
    }
}
