using System;
using System.Runtime.InteropServices;
using VRProp.Native;

namespace VRProp.Transport
{
    /// <summary>Owns a native vrp_session*; closes it when released (after every subscriber on it).</summary>
    internal sealed class SessionHandle : SafeHandle
    {
        private SessionHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { return NativeMethods.vrp_session_close(handle) == 0; }
    }

    /// <summary>
    /// Owns a native vrp_subscriber*; undeclares it when released. It holds a reference on its
    /// session's handle, so the session is closed only after this subscriber is gone.
    /// </summary>
    internal sealed class SubscriberHandle : SafeHandle
    {
        private SessionHandle session;

        private SubscriberHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }

        internal void KeepAlive(SessionHandle s)
        {
            bool added = false;
            s.DangerousAddRef(ref added);
            if (added) session = s;
        }

        protected override bool ReleaseHandle()
        {
            bool ok = NativeMethods.vrp_subscriber_destroy(handle) == 0;
            if (session != null) session.DangerousRelease();
            return ok;
        }
    }
}
