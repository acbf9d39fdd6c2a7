using System;
using System.Runtime.InteropServices;

namespace VRProp.Native
{
    /// <summary>
    /// Every P/Invoke into the native plugin (libvrprop.so / vrprop.dll), mirroring vrprop.h.
    /// One class, plain exported functions only (IL2CPP cannot marshal structs of function pointers).
    /// </summary>
    internal static class NativeMethods
    {
        internal const string LibraryName = "vrprop";

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern uint vrp_api_version();

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr vrp_version_string();

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr vrp_build_info();

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_check_api_version(uint callerApiVersion);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr vrp_status_string(int status);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern IntPtr vrp_last_error();

        // ---- sessions and subscribers (vrprop.h "Sessions", "Subscriber") ----

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_session_options
        {
            public uint size;
            public uint api_version;
            public IntPtr config_json5;
            public IntPtr config_file;
            public int loopback_listen;
            public ushort loopback_port;
        }

        // C# subscribers use queue mode (on_sample NULL) and poll: managed code never runs on zenoh's
        // threads, which Mono cannot shut down once they have entered the runtime.
        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_subscriber_options
        {
            public uint size;
            public IntPtr key_expr;
            public IntPtr on_sample;
            public IntPtr on_drop;
            public IntPtr ctx;
            public uint queue_capacity;
        }

        [StructLayout(LayoutKind.Sequential)]
        internal struct vrp_sample_info
        {
            public uint size;
            public uint key_length;
            public uint data_length;
            public long received_time_ns;
            public ulong dropped;
        }

        internal const int VRP_NO_SAMPLE = 1;
        internal const int VRP_ERROR_BUFFER_TOO_SMALL = -4;

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_session_options_init(ref vrp_session_options options, uint size);

        internal static void Defaults(ref vrp_session_options o)
        {
            NativeLibrary.VerifySuccess(vrp_session_options_init(ref o, (uint)Marshal.SizeOf(typeof(vrp_session_options))));
        }

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_session_open(ref vrp_session_options options, out VRProp.Transport.SessionHandle session);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_session_close(IntPtr session);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_subscriber_options_init(ref vrp_subscriber_options options, uint size);

        internal static void Defaults(ref vrp_subscriber_options o)
        {
            NativeLibrary.VerifySuccess(vrp_subscriber_options_init(ref o, (uint)Marshal.SizeOf(typeof(vrp_subscriber_options))));
        }

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_subscriber_create(VRProp.Transport.SessionHandle session, ref vrp_subscriber_options options,
                                                          out VRProp.Transport.SubscriberHandle subscriber);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_subscriber_poll(VRProp.Transport.SubscriberHandle subscriber, uint timeoutMs, byte[] key,
                                                       uint keyCapacity, byte[] data, uint dataCapacity, ref vrp_sample_info info);

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        internal static extern int vrp_subscriber_destroy(IntPtr subscriber);

        /// <summary>A NUL-terminated UTF-8 copy of s in unmanaged memory (free with Marshal.FreeHGlobal), or Zero for null.</summary>
        internal static IntPtr AllocUtf8(string s)
        {
            if (s == null) return IntPtr.Zero;
            byte[] bytes = System.Text.Encoding.UTF8.GetBytes(s);
            IntPtr p = Marshal.AllocHGlobal(bytes.Length + 1);
            Marshal.Copy(bytes, 0, p, bytes.Length);
            Marshal.WriteByte(p, bytes.Length, 0);
            return p;
        }

        /// <summary>Reads a NUL-terminated UTF-8 string owned by the native side.</summary>
        internal static string Utf8(IntPtr p)
        {
            if (p == IntPtr.Zero) return string.Empty;
            int n = 0;
            while (Marshal.ReadByte(p, n) != 0) n++;
            var bytes = new byte[n];
            Marshal.Copy(p, bytes, 0, n);
            return System.Text.Encoding.UTF8.GetString(bytes);
        }
    }
}
