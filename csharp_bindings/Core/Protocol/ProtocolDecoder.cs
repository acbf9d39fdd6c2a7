using System;
using System.Text;

namespace VRProp.Protocol
{
    /// <summary>
    /// Decoder of protocol v1 (protocol/README.md). Every length is checked before the bytes it
    /// covers are read, so hostile input yields a DecodeError, never an exception from the runtime.
    /// </summary>
    public static class ProtocolDecoder
    {
        public const byte VersionMajor = 1;
        public const byte VersionMinor = 0;
        public const int HeaderSize = 12;
        public const int RecordFixedSize = 64;
        public const int CameraPoseSize = 60;
        public const int MaxWeights = 1024;
        public const int MaxBundleRecords = 256;
        public const int MaxPropId = 64;
        public const double QuaternionTolerance = 1e-3;

        static ProtocolDecoder()
        {
            // Floats are read with BitConverter, which uses the host's byte order.
            if (!BitConverter.IsLittleEndian) throw new PlatformNotSupportedException("VRProp.Protocol needs a little-endian host");
        }

        /// <summary>Decodes one message or throws ProtocolException naming the broken rule.</summary>
        public static Message Decode(byte[] data)
        {
            Message m;
            string detail;
            DecodeError e = TryDecode(data, 0, data == null ? 0 : data.Length, out m, out detail);
            if (e != DecodeError.None) throw new ProtocolException(e, detail);
            return m;
        }

        /// <summary>Decodes data[offset, offset+count). Returns None and the message, or the error and why.</summary>
        public static DecodeError TryDecode(byte[] data, int offset, int count, out Message message, out string detail)
        {
            message = null;
            var r = new Reader(data, offset, count);
            Result res = DecodeMessage(r, out message);
            detail = res.Detail;
            if (res.Error != DecodeError.None) message = null;
            return res.Error;
        }

        private struct Result
        {
            public DecodeError Error;
            public string Detail;
            public static readonly Result Ok = new Result { Error = DecodeError.None, Detail = "" };
            public bool IsOk { get { return Error == DecodeError.None; } }
        }

        private static Result Fail(DecodeError e, string where, string what)
        {
            return new Result { Error = e, Detail = DecodeErrors.Name(e) + ": " + where + ": " + what };
        }

        /// <summary>A bounds-checked window on a byte array; offsets are relative to its start.</summary>
        private struct Reader
        {
            private readonly byte[] data;
            private readonly int start;
            public readonly int Length;

            public Reader(byte[] data, int start, int length)
            {
                if (data == null) { data = new byte[0]; start = 0; length = 0; }
                if (start < 0 || length < 0 || start > data.Length || length > data.Length - start)
                    throw new ArgumentOutOfRangeException("offset/count", "window lies outside the array");
                this.data = data;
                this.start = start;
                Length = length;
            }

            public Reader Slice(int at, int length) { return new Reader(data, start + at, length); }
            public byte U8(int at) { return data[start + at]; }
            public ushort U16(int at) { return (ushort)(data[start + at] | (data[start + at + 1] << 8)); }
            public uint U32(int at) { return (uint)U16(at) | ((uint)U16(at + 2) << 16); }
            public ulong U64(int at) { return (ulong)U32(at) | ((ulong)U32(at + 4) << 32); }
            public float F32(int at) { return BitConverter.ToSingle(data, start + at); }
            public Vec3 V3(int at) { return new Vec3(F32(at), F32(at + 4), F32(at + 8)); }
            public Quat Q(int at) { return new Quat(F32(at), F32(at + 4), F32(at + 8), F32(at + 12)); }
        }

        private static Result DecodeMessage(Reader r, out Message message)
        {
            message = null;
            const string msg = "message";
            if (r.Length < HeaderSize) return Fail(DecodeError.Truncated, msg, r.Length + " bytes, the header needs 12");
            if (r.U8(0) != 'V' || r.U8(1) != 'R' || r.U8(2) != 'P' || r.U8(3) != 'M')
                return Fail(DecodeError.BadMagic, msg, "first four bytes are not VRPM");
            if (r.U8(4) != VersionMajor)
                return Fail(DecodeError.UnsupportedVersion, msg, "protocol version " + r.U8(4) + ".x, this reader supports 1.x");
            ushort type = r.U16(6);
            if (type < 1 || type > 3) return Fail(DecodeError.UnknownMessageType, msg, "message type " + type);
            long end = HeaderSize + (long)r.U32(8);
            if (r.Length < end) return Fail(DecodeError.Truncated, msg, r.Length + " bytes, header announces " + end);
            if (r.Length > end) return Fail(DecodeError.LengthMismatch, msg, r.Length + " bytes, header announces " + end);

            Reader body = r.Slice(HeaderSize, r.Length - HeaderSize);
            var m = new Message { Type = (MessageType)type, VersionMinor = r.U8(5) };
            Result res;
            if (m.Type == MessageType.PropState)
            {
                PropState s;
                res = DecodeRecord(body, "record", out s);
                m.Records = new[] { s };
            }
            else if (m.Type == MessageType.FrameBundle)
            {
                res = DecodeBundle(body, out m.Records);
            }
            else
            {
                m.Records = new PropState[0];
                res = DecodeCamera(body, out m.Camera);
            }
            if (res.IsOk) message = m;
            return res;
        }

        private static bool PropIdChar(byte c)
        {
            return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
        }

        private static Result DecodeRecord(Reader r, string where, out PropState state)
        {
            state = null;
            if (r.Length < RecordFixedSize) return Fail(DecodeError.Truncated, where, r.Length + " bytes, fixed part needs 64");
            byte frame = r.U8(56), tracking = r.U8(57), idLength = r.U8(58);
            int weightCount = r.U16(60);
            if (frame > 1) return Fail(DecodeError.InvalidEnum, where, "frame value " + frame + " is not defined");
            if (tracking > 2) return Fail(DecodeError.InvalidEnum, where, "tracking_state value " + tracking + " is not defined");
            if (idLength < 1 || idLength > MaxPropId)
                return Fail(DecodeError.InvalidPropId, where, "prop_id_length " + idLength + " outside 1-64");
            if (weightCount > MaxWeights) return Fail(DecodeError.TooMany, where, "weight_count " + weightCount + " over 1024");
            int idEnd = RecordFixedSize + idLength;
            if (idEnd > r.Length) return Fail(DecodeError.Truncated, where, "prop_id runs past the record");
            var id = new byte[idLength];
            for (int i = 0; i < idLength; i++)
            {
                id[i] = r.U8(RecordFixedSize + i);
                if (!PropIdChar(id[i])) return Fail(DecodeError.InvalidPropId, where, "prop_id has characters outside [A-Za-z0-9_-]");
            }
            int weightsEnd = idEnd + 4 * weightCount;
            if (weightsEnd > r.Length)
                return Fail(DecodeError.WeightsOutOfBounds, where,
                            weightCount + " weights need " + weightsEnd + " bytes, record has " + r.Length);
            var weights = new float[weightCount];
            for (int i = 0; i < weightCount; i++) weights[i] = r.F32(idEnd + 4 * i);
            var s = new PropState
            {
                Sequence = r.U64(0), CaptureTimeNs = r.U64(8), PublishTimeNs = r.U64(16),
                Position = r.V3(24), Orientation = r.Q(36), Confidence = r.F32(52),
                Frame = (Frame)frame, TrackingState = (TrackingState)tracking,
                PropId = Encoding.ASCII.GetString(id), Weights = weights,
            };
            Result res = CheckValues(where, s.Position, s.Orientation, s.Confidence, weights);
            if (res.IsOk) state = s;
            return res;
        }

        private static Result DecodeBundle(Reader body, out PropState[] records)
        {
            records = null;
            if (body.Length < 4) return Fail(DecodeError.Truncated, "message", "frame bundle body shorter than 4 bytes");
            int count = body.U16(0);
            if (count > MaxBundleRecords) return Fail(DecodeError.TooMany, "message", "frame bundle count " + count + " over 256");
            var list = new PropState[count];
            int off = 4;
            for (int i = 0; i < count; i++)
            {
                string where = "record " + i;
                if (body.Length - off < 4) return Fail(DecodeError.Truncated, where, "no room for its length");
                uint length = body.U32(off);
                off += 4;
                if (length > (uint)(body.Length - off)) return Fail(DecodeError.Truncated, where, "length " + length + " runs past the body");
                Result res = DecodeRecord(body.Slice(off, (int)length), where, out list[i]);
                if (!res.IsOk) return res;
                off += (int)length;
            }
            records = list;  // bytes after the last record: fields of a newer minor version
            return Result.Ok;
        }

        private static Result DecodeCamera(Reader body, out CameraPose pose)
        {
            pose = null;
            const string where = "camera pose";
            if (body.Length < CameraPoseSize) return Fail(DecodeError.Truncated, where, "body shorter than 60 bytes");
            byte tracking = body.U8(56);
            if (tracking > 2) return Fail(DecodeError.InvalidEnum, where, "tracking_state value " + tracking + " is not defined");
            var c = new CameraPose
            {
                Sequence = body.U64(0), CaptureTimeNs = body.U64(8), PublishTimeNs = body.U64(16),
                Position = body.V3(24), Orientation = body.Q(36), Confidence = body.F32(52),
                TrackingState = (TrackingState)tracking,
            };
            Result res = CheckValues(where, c.Position, c.Orientation, c.Confidence, new float[0]);
            if (res.IsOk) pose = c;
            return res;
        }

        private static bool Finite(float v) { return !float.IsNaN(v) && !float.IsInfinity(v); }

        private static Result CheckValues(string where, Vec3 p, Quat q, float confidence, float[] weights)
        {
            bool finite = Finite(p.X) && Finite(p.Y) && Finite(p.Z) && Finite(q.X) && Finite(q.Y) && Finite(q.Z) &&
                          Finite(q.W) && Finite(confidence);
            foreach (float w in weights) finite = finite && Finite(w);
            if (!finite) return Fail(DecodeError.NonFinite, where, "NaN or infinity in position, orientation, confidence or weights");
            // The norm in double, as every codec computes it, so all agree at the tolerance's edge.
            double norm = Math.Sqrt((double)q.X * q.X + (double)q.Y * q.Y + (double)q.Z * q.Z + (double)q.W * q.W);
            if (Math.Abs(norm - 1.0) > QuaternionTolerance)
                return Fail(DecodeError.NotUnitQuaternion, where, "orientation has norm " + norm.ToString("G6") + ", not 1");
            if (!(confidence >= 0f && confidence <= 1f))
                return Fail(DecodeError.OutOfRange, where, "confidence " + confidence + " outside 0-1");
            for (int i = 0; i < weights.Length; i++)
                if (!(weights[i] >= 0f && weights[i] <= 1f))
                    return Fail(DecodeError.OutOfRange, where, "weight " + i + " = " + weights[i] + " outside 0-1");
            return Result.Ok;
        }
    }
}
