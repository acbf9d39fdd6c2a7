using System;
using System.Runtime.InteropServices;
using VRProp.Native;

namespace VRProp.Transport
{
    /// <summary>
    /// Raw zenoh samples of a key expression, queued by the native plugin and taken with TryTake
    /// from the caller's thread (a game loop's Update, a console loop). Nothing runs on zenoh's threads.
    /// </summary>
    public sealed class Subscriber : IDisposable
    {
        private readonly SubscriberHandle handle;
        private byte[] key = new byte[256];
        private byte[] data = new byte[4096];
        private NativeMethods.vrp_sample_info info;

        /// <param name="session">the session; it stays open while this subscriber exists</param>
        /// <param name="keyExpr">a zenoh key expression, e.g. "vrprop/lab/**"</param>
        /// <param name="queueCapacity">samples kept between polls; when full, the oldest is dropped (and counted)</param>
        public Subscriber(Session session, string keyExpr, int queueCapacity = 1024)
        {
            if (session == null) throw new ArgumentNullException("session");
            if (queueCapacity < 1) throw new ArgumentOutOfRangeException("queueCapacity", "must be at least 1");
            var o = new NativeMethods.vrp_subscriber_options();
            NativeMethods.Defaults(ref o);
            o.queue_capacity = (uint)queueCapacity;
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
            info.size = (uint)Marshal.SizeOf(typeof(NativeMethods.vrp_sample_info));
        }

        /// <summary>Samples the queue dropped so far because it was full.</summary>
        public ulong Dropped { get { return info.dropped; } }

        /// <summary>
        /// Takes the oldest sample, waiting up to timeoutMs (0: not at all). The payload is
        /// payload[0, length) and stays valid until the next call.
        /// </summary>
        public bool TryTake(int timeoutMs, out string keyExpr, out byte[] payload, out int length, out long receivedUnixNs)
        {
            while (true)
            {
                int status = NativeMethods.vrp_subscriber_poll(handle, (uint)Math.Max(0, timeoutMs), key, (uint)key.Length, data,
                                                               (uint)data.Length, ref info);
                if (status == NativeMethods.VRP_ERROR_BUFFER_TOO_SMALL)
                {
                    if (info.key_length + 1 > key.Length) key = new byte[info.key_length + 1];
                    if (info.data_length > data.Length) data = new byte[Math.Max(info.data_length, 2 * data.Length)];
                    timeoutMs = 0;
                    continue;
                }
                if (status == NativeMethods.VRP_NO_SAMPLE)
                {
                    keyExpr = null;
                    payload = null;
                    length = 0;
                    receivedUnixNs = 0;
                    return false;
                }
                NativeLibrary.VerifySuccess(status);
                keyExpr = System.Text.Encoding.UTF8.GetString(key, 0, (int)info.key_length);
                payload = data;
                length = (int)info.data_length;
                receivedUnixNs = info.received_time_ns;
                return true;
            }
        }

        public void Dispose()
        {
            if (handle != null) handle.Dispose();
        }
    }
}
