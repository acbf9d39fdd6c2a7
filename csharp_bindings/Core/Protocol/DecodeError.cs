using System;

namespace VRProp.Protocol
{
    /// <summary>One value per rule of protocol/README.md §5.</summary>
    public enum DecodeError
    {
        None = 0,
        Truncated,
        LengthMismatch,
        BadMagic,
        UnsupportedVersion,
        UnknownMessageType,
        InvalidEnum,
        InvalidPropId,
        TooMany,
        WeightsOutOfBounds,
        NonFinite,
        NotUnitQuaternion,
        OutOfRange,
    }

    public static class DecodeErrors
    {
        private static readonly string[] Names =
        {
            "none", "truncated", "length_mismatch", "bad_magic", "unsupported_version", "unknown_message_type",
            "invalid_enum", "invalid_prop_id", "too_many", "weights_out_of_bounds", "non_finite",
            "not_unit_quaternion", "out_of_range",
        };

        /// <summary>The spec's name of the error, e.g. "bad_magic".</summary>
        public static string Name(DecodeError e)
        {
            int i = (int)e;
            return i >= 0 && i < Names.Length ? Names[i] : "unknown";
        }
    }

    /// <summary>Thrown by ProtocolDecoder.Decode; TryDecode reports the same without throwing.</summary>
    public sealed class ProtocolException : Exception
    {
        public DecodeError Error { get; private set; }

        public ProtocolException(DecodeError error, string detail) : base(detail) { Error = error; }
    }
}
