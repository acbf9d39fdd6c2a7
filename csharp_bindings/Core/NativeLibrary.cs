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

        /// <summary>
        /// Throws unless the loaded library can serve these bindings: its API version, and the size of
        /// each options struct (the vrp_*_default functions write the library's whole struct, so one
        /// of another size would overrun these bindings' copy).
        /// </summary>
        public static void EnsureCompatible()
        {
            int status;
            try
            {
                status = NativeMethods.vrp_check_api_version(ApiVersion.Bindings.Packed);
            }
            catch (System.DllNotFoundException e)
            {
                throw new VRPropException(NotFound, "VRP_ERROR_LIBRARY_NOT_FOUND", NotFoundMessage(e.Message));
            }
            catch (System.EntryPointNotFoundException e)
            {
                throw new VRPropException(NotFound, "VRP_ERROR_LIBRARY_NOT_FOUND",
                                          "a library named " + NativeMethods.LibraryName + " was found but is not VRProp's (" + e.Message + ")");
            }
            VerifySuccess(status);
            CheckSize("vrp_tracker_options", TrackerNative.vrp_tracker_options_init_raw,
                      System.Runtime.InteropServices.Marshal.SizeOf(typeof(TrackerNative.vrp_tracker_options)));
            CheckSize("vrp_board_options", TrackerNative.vrp_board_options_init_raw,
                      System.Runtime.InteropServices.Marshal.SizeOf(typeof(TrackerNative.vrp_board_options)));
        }

        private const int VersionMismatch = -2;
        private const int NotFound = -100;  // not a vrp_status: the library itself is missing

        /// <summary>The native library's file on this platform, as the loader looks for it.</summary>
        public static string ExpectedFileName
        {
            get
            {
                switch (System.Environment.OSVersion.Platform)
                {
                    case System.PlatformID.Win32NT: return NativeMethods.LibraryName + ".dll";
                    case System.PlatformID.MacOSX: return "lib" + NativeMethods.LibraryName + ".dylib";
                    default:
                        // Mono reports macOS as Unix; the kernel's name tells them apart.
                        return System.IO.Directory.Exists("/System/Library/CoreServices")
                            ? "lib" + NativeMethods.LibraryName + ".dylib" : "lib" + NativeMethods.LibraryName + ".so";
                }
            }
        }

        private static string NotFoundMessage(string loaderMessage)
        {
            string platform = System.Environment.OSVersion.Platform + (System.Environment.Is64BitProcess ? " 64-bit" : " 32-bit");
            return "the VRProp native library " + ExpectedFileName + " was not found for " + platform + ". Build it with `make build` " +
                   "(build/native/lib) and put its folder on the library path (LD_LIBRARY_PATH on Linux, PATH on Windows, " +
                   "DYLD_LIBRARY_PATH on macOS) or beside the program; in Unity it belongs in the package's Runtime/Plugins/<platform>/ " +
                   "(only Linux x86_64 is built so far). The loader said: " + loaderMessage;
        }
        private const int ScratchBytes = 4096;   // larger than any options struct

        private static void CheckSize(string name, System.Func<System.IntPtr, uint, int> init, int bindingSize)
        {
            System.IntPtr scratch = System.Runtime.InteropServices.Marshal.AllocHGlobal(ScratchBytes);
            try
            {
                VerifySuccess(init(scratch, ScratchBytes));   // the library's whole struct: it writes its own size
                int librarySize = System.Runtime.InteropServices.Marshal.ReadInt32(scratch);
                if (librarySize != bindingSize)
                    throw new VRPropException(VersionMismatch, "VRP_ERROR_VERSION_MISMATCH", name + " is " + librarySize +
                                              " bytes in the library and " + bindingSize + " in these bindings: use bindings of the library's version");
            }
            finally
            {
                System.Runtime.InteropServices.Marshal.FreeHGlobal(scratch);
            }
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
