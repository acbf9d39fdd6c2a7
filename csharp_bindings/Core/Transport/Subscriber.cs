using System;
using System.Runtime.InteropServices;
using System.Threading;
using VRProp.Native;

namespace VRProp.Transport
{
    /// <summary>Receives a raw sample: its key expression, its payload, and when it arrived (ns since the Unix epoch).</summary>
    public delegate void SampleHandler(string key, byte[] payload, long receivedUnixNs);

    /// <summary>
    /// Raw zenoh samples of a key expression, through the native plugin. The handler runs on a
    /// zenoh thread; an exception it throws is counted (HandlerErrors), never let into native code.
    /// </summary>
    public sealed class Subscriber : IDisposable
    {
        private static readonly NativeMethods.SampleCallback SampleThunk = OnSample;
        private static readonly NativeMethods.DropCallback DropThunk = OnDrop;
        private static readonly IntPtr SamplePtr = Marshal.GetFunctionPointerForDelegate(SampleThunk);
        private static readonly IntPtr DropPtr = Marshal.GetFunctionPointerForDelegate(DropThunk);
        private static readonly DateTime Epoch = new DateTime(1970, 1, 1, 0, 0, 0, DateTimeKind.Utc);

        private readonly SubscriberHandle handle;
        private readonly SampleHandler handler;
        private long handlerErrors;

        public Subscriber(Session session, string keyExpr, SampleHandler handler)
        {
            if (session == null) throw new ArgumentNullException("session");
            if (handler == null) throw new ArgumentNullException("handler");
            this.handler = handler;
            var o = new NativeMethods.vrp_subscriber_options();
            NativeMethods.vrp_subscriber_options_default(ref o);
            o.on_sample = SamplePtr;
            o.on_drop = DropPtr;
            // The native side owns this GCHandle from here on: on_drop frees it, even if creation fails.
            o.ctx = GCHandle.ToIntPtr(GCHandle.Alloc(this));
            o.key_expr = NativeMethods.AllocUtf8(keyExpr ?? "vrprop/**");
            try
            {
                NativeLibrary.VerifySuccess(NativeMethods.vrp_subscriber_create(session.Handle, ref o, out handle));
                handle.KeepAlive(session.Handle);
            }
            finally
            {
                Marshal.FreeHGlobal(o.key_expr);
            }
        }

        /// <summary>Exceptions thrown by the handler (each one dropped that sample only).</summary>
        public long HandlerErrors { get { return Interlocked.Read(ref handlerErrors); } }

        /// <summary>Wall-clock now in ns since the Unix epoch, the clock of the protocol's timestamps.</summary>
        public static long UnixNowNs() { return (DateTime.UtcNow - Epoch).Ticks * 100; }

        [MonoPInvokeCallback(typeof(NativeMethods.SampleCallback))]
        private static void OnSample(IntPtr ctx, IntPtr key, UIntPtr keyLength, IntPtr data, UIntPtr size)
        {
            long now = UnixNowNs();
            Subscriber self = null;
            try
            {
                self = (Subscriber)GCHandle.FromIntPtr(ctx).Target;
                var keyBytes = new byte[(int)keyLength];
                Marshal.Copy(key, keyBytes, 0, keyBytes.Length);
                var payload = new byte[(int)size];
                if (payload.Length > 0) Marshal.Copy(data, payload, 0, payload.Length);
                self.handler(System.Text.Encoding.UTF8.GetString(keyBytes), payload, now);
            }
            catch (Exception)
            {
                if (self != null) Interlocked.Increment(ref self.handlerErrors);
            }
        }

        [MonoPInvokeCallback(typeof(NativeMethods.DropCallback))]
        private static void OnDrop(IntPtr ctx)
        {
            GCHandle.FromIntPtr(ctx).Free();
        }

        public void Dispose()
        {
            if (handle != null) handle.Dispose();
        }
    }
}
