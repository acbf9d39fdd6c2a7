using VRProp.Native;

namespace VRProp
{
    /// <summary>Facts about the loaded native plugin, and the one place native statuses become exceptions.</summary>
    public static class NativeLibrary
    {
        /// <summary>The C ABI version the loaded library implements.</summary>
        public static ApiVersion ApiVersion { get { return new ApiVersion(NativeMethods.vrp_api_version()); } }

        /// <summary>Product version of the loaded library, e.g. "0.1.0".</summary>
        public static string Version { get { return NativeMethods.Utf8(NativeMethods.vrp_version_string()); } }

        /// <summary>One line naming the build and the versions of what it links.</summary>
        public static string BuildInfo { get { return NativeMethods.Utf8(NativeMethods.vrp_build_info()); } }

        /// <summary>Throws unless the loaded library can serve these bindings.</summary>
        public static void EnsureCompatible()
        {
            VerifySuccess(NativeMethods.vrp_check_api_version(ApiVersion.Bindings.Packed));
        }

        /// <summary>Turns a failing vrp_status into a VRPropException carrying the native message.</summary>
        internal static void VerifySuccess(int status)
        {
            if (status == 0) return;
            throw new VRPropException(status, NativeMethods.Utf8(NativeMethods.vrp_status_string(status)),
                                      NativeMethods.Utf8(NativeMethods.vrp_last_error()));
        }
    }
}
