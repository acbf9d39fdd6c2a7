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
