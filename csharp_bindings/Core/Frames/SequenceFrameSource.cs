using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.IO;
using System.Runtime.InteropServices;
using VRProp.Bundles;
using VRProp.Tracking;

namespace VRProp.Frames
{
    /// <summary>
    /// Frames of a recorded sequence (the format of samples/README.md: sequence.json, 8-bit RGB and
    /// 16-bit millimetre depth PNGs), as a camera would give them: paced by their timestamps (or as
    /// fast as asked), stamped with the time they are handed over, optionally looping. Also gives
    /// the sequence's board and its props' bundle folders, so a tracker can be made from it alone.
    /// A bad sequence.json is an InvalidDataException naming the file and field; a frame that cannot
    /// be read is skipped and counted (BadFrames, LastError), never thrown.
    /// </summary>
    public sealed class SequenceFrameSource : IFrameSource
    {
        /// <summary>The sequence.json "format" this reader accepts.</summary>
        public const string Format = "vrprop-sequence";

        private readonly string folder;
        private readonly List<FrameFiles> frames = new List<FrameFiles>();
        private readonly Stopwatch clock = Stopwatch.StartNew();
        private readonly bool realtime, loop;
        private GCHandle colorPin, depthPin;
        private int next;
        private double firstFrameSeconds = double.NaN;
        private ulong firstTimestampNs;

        private struct FrameFiles
        {
            public string Color, Depth;
            public ulong TimestampNs;
        }

        /// <param name="folder">the sequence folder (holding sequence.json)</param>
        /// <param name="realtime">hand frames over when their timestamps say (else each call gives the next)</param>
        /// <param name="loop">start again after the last frame</param>
        public SequenceFrameSource(string folder, bool realtime = true, bool loop = false)
        {
            this.folder = Path.GetFullPath(folder);
            this.realtime = realtime;
            this.loop = loop;
            string file = Path.Combine(this.folder, "sequence.json");
            Func<string, string, Exception> error = (at, why) => new InvalidDataException(at + ": " + why);
            Dictionary<string, object> root = JsonFields.ReadObject(file, error, "a sequence folder holds sequence.json and frames/");
            var json = new JsonFields(file, error);
            if (json.Str(root, "format") != Format) json.Fail("format", "must be '" + Format + "'");
            Intrinsics = ReadIntrinsics(json, json.Obj(root, "intrinsics"));
            DepthScale = (float)json.Num(root, "depth_scale_m");
            if (!(DepthScale > 0)) json.Fail("depth_scale_m", "must be positive");
            Board = json.Has(root, "board") ? ReadBoard(json, json.Obj(root, "board")) : null;
            BundlePaths = ReadBundles(json, json.List(root, "props"));
            ReadFrames(json, json.List(root, "frames"));
            if (frames.Count == 0) json.Fail("frames", "must list at least one frame");
        }

        public Intrinsics Intrinsics { get; private set; }
        public float DepthScale { get; private set; }
        /// <summary>The sequence's ArUco board (the world frame); null when it names none.</summary>
        public BoardOptions Board { get; private set; }
        /// <summary>The props' bundle folders, resolved against the sequence folder.</summary>
        public string[] BundlePaths { get; private set; }
        public int FrameCount { get { return frames.Count; } }
        /// <summary>Frames handed over so far (a loop counts every pass).</summary>
        public long Delivered { get; private set; }
        /// <summary>Frames skipped because a file was missing or unreadable.</summary>
        public long BadFrames { get; private set; }
        public string LastError { get; private set; }
        /// <summary>True once the last frame was handed over (never with loop).</summary>
        public bool Finished { get { return !loop && next >= frames.Count; } }

        public bool TryGetFrame(out RgbdFrame frame)
        {
            frame = default(RgbdFrame);
            while (!Finished)
            {
                if (next >= frames.Count) { next = 0; firstFrameSeconds = double.NaN; }
                FrameFiles f = frames[next];
                double now = clock.Elapsed.TotalSeconds;
                if (double.IsNaN(firstFrameSeconds)) { firstFrameSeconds = now; firstTimestampNs = f.TimestampNs; }
                if (realtime && now - firstFrameSeconds < (f.TimestampNs - firstTimestampNs) * 1e-9) return false;  // not yet due
                next++;
                if (Load(f, ref frame)) return true;
            }
            return false;
        }

        private bool Load(FrameFiles f, ref RgbdFrame frame)
        {
            Png color, depth;
            try
            {
                color = Png.Read(f.Color);
                depth = Png.Read(f.Depth);
                if (color.Channels != 3 || color.BitDepth != 8) throw new InvalidDataException(f.Color + ": not 8-bit RGB");
                if (depth.Channels != 1 || depth.BitDepth != 16) throw new InvalidDataException(f.Depth + ": not 16-bit grey");
                if (color.Width != Intrinsics.Width || color.Height != Intrinsics.Height || depth.Width != Intrinsics.Width || depth.Height != Intrinsics.Height)
                    throw new InvalidDataException(f.Color + ": frame size differs from the intrinsics' " + Intrinsics.Width + "x" + Intrinsics.Height);
            }
            catch (InvalidDataException e)
            {
                BadFrames++;
                LastError = e.Message;
                return false;
            }
            Unpin();
            colorPin = GCHandle.Alloc(color.Pixels, GCHandleType.Pinned);
            depthPin = GCHandle.Alloc(depth.Samples16(), GCHandleType.Pinned);
            frame.Color = colorPin.AddrOfPinnedObject();
            frame.ColorFormat = PixelFormat.Rgb8;
            frame.Depth = depthPin.AddrOfPinnedObject();
            frame.DepthFormat = DepthFormat.U16;
            frame.DepthScale = DepthScale;
            frame.CaptureTimeNs = UnixNowNs();
            Delivered++;
            return true;
        }

        private static ulong UnixNowNs() { return (ulong)(DateTime.UtcNow - new DateTime(1970, 1, 1, 0, 0, 0, DateTimeKind.Utc)).Ticks * 100UL; }

        private void Unpin()
        {
            if (colorPin.IsAllocated) colorPin.Free();
            if (depthPin.IsAllocated) depthPin.Free();
        }

        public void Dispose() { Unpin(); }

        private static Intrinsics ReadIntrinsics(JsonFields json, Dictionary<string, object> k)
        {
            var i = new Intrinsics(json.Num(k, "fx", "intrinsics"), json.Num(k, "fy", "intrinsics"), json.Num(k, "cx", "intrinsics"),
                                   json.Num(k, "cy", "intrinsics"), json.Int(k, "width", "intrinsics"), json.Int(k, "height", "intrinsics"));
            if (!(i.Fx > 0 && i.Fy > 0 && i.Width > 0 && i.Height > 0)) json.Fail("intrinsics", "must have positive fx, fy, width and height");
            return i;
        }

        private static BoardOptions ReadBoard(JsonFields json, Dictionary<string, object> b)
        {
            return new BoardOptions
            {
                Dictionary = json.Str(b, "dictionary", "board"), MarkersX = json.Int(b, "markers_x", "board"),
                MarkersY = json.Int(b, "markers_y", "board"), MarkerLengthM = (float)json.Num(b, "marker_length_m", "board"),
                MarkerSeparationM = (float)json.Num(b, "marker_separation_m", "board"), FirstMarkerId = json.Int(b, "first_marker_id", "board"),
            };
        }

        private string[] ReadBundles(JsonFields json, List<object> props)
        {
            var paths = new string[props.Count];
            for (int i = 0; i < props.Count; i++)
                paths[i] = Path.GetFullPath(Path.Combine(folder, json.Str(json.AsObj(props[i], "props[" + i + "]"), "bundle", "props[" + i + "]")));
            return paths;
        }

        private void ReadFrames(JsonFields json, List<object> list)
        {
            for (int i = 0; i < list.Count; i++)
            {
                string where = "frames[" + i + "]";
                Dictionary<string, object> f = json.AsObj(list[i], where);
                frames.Add(new FrameFiles
                {
                    Color = Path.Combine(folder, json.Str(f, "color", where)), Depth = Path.Combine(folder, json.Str(f, "depth", where)),
                    TimestampNs = json.U64(f, "timestamp_ns", where),
                });
            }
        }
    }
}
