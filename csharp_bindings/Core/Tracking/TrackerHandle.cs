using System;
using System.Runtime.InteropServices;
using VRProp.Native;

namespace VRProp.Tracking
{
    /// <summary>Owns a native vrp_tracker*; destroys it exactly once, from Dispose or the finaliser.</summary>
    internal sealed class TrackerHandle : SafeHandle
    {
        private TrackerHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { return TrackerNative.vrp_tracker_destroy(handle) == 0; }
    }
}
