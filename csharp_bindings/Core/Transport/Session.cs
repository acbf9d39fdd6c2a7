using System;
using System.Runtime.InteropServices;
using VRProp.Native;

namespace VRProp.Transport
{
    /// <summary>How to open a zenoh session; with neither config set, a loopback peer on Port.</summary>
    public sealed class SessionOptions
    {
        /// <summary>A zenoh JSON5 config (text). Wins over ConfigFile.</summary>
        public string ConfigJson5;
        /// <summary>Path of a zenoh JSON5 config file (e.g. one that connects to a zenoh router).</summary>
        public string ConfigFile;
        /// <summary>Loopback default only: listen on Port (the long-lived side) instead of connecting to it.</summary>
        public bool Listen;
        /// <summary>Loopback default only: the TCP port on 127.0.0.1.</summary>
        public ushort Port = 7447;
    }

    /// <summary>A zenoh session of the native plugin. Subscribers keep it open until they are disposed.</summary>
    public sealed class Session : IDisposable
    {
        internal readonly SessionHandle Handle;

        public Session() : this(new SessionOptions()) { }

        public Session(SessionOptions options)
        {
            NativeLibrary.EnsureCompatible();
            if (options == null) throw new ArgumentNullException("options");
            var o = new NativeMethods.vrp_session_options();
            NativeMethods.Defaults(ref o);
            o.loopback_listen = options.Listen ? 1 : 0;
            o.loopback_port = options.Port;
            try
            {
                o.config_json5 = NativeMethods.AllocUtf8(options.ConfigJson5);
                o.config_file = NativeMethods.AllocUtf8(options.ConfigFile);
                NativeLibrary.VerifySuccess(NativeMethods.vrp_session_open(ref o, out Handle));
            }
            finally
            {
                if (o.config_json5 != IntPtr.Zero) Marshal.FreeHGlobal(o.config_json5);
                if (o.config_file != IntPtr.Zero) Marshal.FreeHGlobal(o.config_file);
            }
        }

        public void Dispose() { Handle.Dispose(); }
    }
}
