namespace VRProp
{
    /// <summary>The packed API version scheme of vrprop.h: major.minor.patch in 10/10/12 bits.</summary>
    public struct ApiVersion
    {
        /// <summary>The C ABI version these bindings were written against (VRP_API_VERSION).</summary>
        public static readonly ApiVersion Bindings = new ApiVersion(0, 4, 0);  // vrprop.h 0.4 (vrp_tracker_options.prop_threads)

        public readonly uint Packed;

        public ApiVersion(uint major, uint minor, uint patch)
        {
            Packed = (major << 22) | (minor << 12) | patch;
        }

        public ApiVersion(uint packed) { Packed = packed; }

        public uint Major { get { return Packed >> 22; } }
        public uint Minor { get { return (Packed >> 12) & 0x3FFu; } }
        public uint Patch { get { return Packed & 0xFFFu; } }

        public override string ToString() { return Major + "." + Minor + "." + Patch; }
    }
}
