using System;
using System.IO;
using NUnit.Framework;
using VRProp.Frames;
using VRProp.Protocol;
using VRProp.Tracking;

namespace VRProp.Tests
{
    /// <summary>A recorded sequence read as a camera's frames and tracked in process; bad sequences and frames named.</summary>
    [TestFixture]
    public class SequenceTests
    {
        private string dir;

        private static string Golden(string file) { return TestEnvironment.Repo(Path.Combine("native_plugin", "tests", "data", "tracking", "box", file)); }

        // A two-frame sequence of the golden box frame (paths may be absolute), and a third whose files are missing.
        private static string SequenceJson(string color, string depth, string extra = "")
        {
            string frame = "{\"index\": %i, \"timestamp_ns\": 1765000000%i00000000, \"color\": \"" + color + "\", \"depth\": \"" + depth + "\"}";
            return "{\"format\": \"vrprop-sequence\", \"format_version\": 1, " +
                   "\"intrinsics\": {\"fx\": 622.084, \"fy\": 622.154, \"cx\": 426.034, \"cy\": 245.07, \"width\": 848, \"height\": 480}, " +
                   "\"depth_scale_m\": 0.001, \"fps\": 10, " + extra +
                   "\"props\": [{\"name\": \"box\", \"bundle\": \"" + TestEnvironment.Repo("samples/props/box").Replace("\\", "/") + "\"}], " +
                   "\"frames\": [" + frame.Replace("%i", "0") + ", " + frame.Replace("%i", "1") + ", " +
                   "{\"index\": 2, \"timestamp_ns\": 1765000000200000000, \"color\": \"frames/gone.png\", \"depth\": \"frames/gone.png\"}]}";
        }

        [SetUp]
        public void MakeFolder()
        {
            dir = Path.Combine(Path.GetTempPath(), "vrprop_sequence_" + Guid.NewGuid().ToString("N"));
            Directory.CreateDirectory(dir);
            File.WriteAllText(Path.Combine(dir, "sequence.json"), SequenceJson(Golden("frame0_color.png"), Golden("frame0_depth.png")));
        }

        [TearDown]
        public void RemoveFolder() { Directory.Delete(dir, true); }

        [Test]
        public void ASequencesFramesAreTrackedAsTheSameArraysAre()
        {
            using (var source = new SequenceFrameSource(dir, realtime: false))
            using (var tracker = new Tracker(new TrackerOptions { Intrinsics = source.Intrinsics, BundlePaths = source.BundlePaths }))
            using (var reference = new Tracker(new TrackerOptions { BundlePaths = source.BundlePaths }))
            {
                Assert.AreEqual(3, source.FrameCount);
                Assert.AreEqual(848, source.Intrinsics.Width);
                Assert.IsNull(source.Board);
                Png color = Png.Read(Golden("frame0_color.png")), depth = Png.Read(Golden("frame0_depth.png"));
                RgbdFrame frame;
                int frames = 0;
                while (source.TryGetFrame(out frame))
                {
                    tracker.ProcessFrame(frame);
                    reference.ProcessFrame(color.Pixels, PixelFormat.Rgb8, depth.Samples16(), 0.001f, frame.CaptureTimeNs);
                    PropState got = tracker.GetResult(0), want = reference.GetResult(0);
                    Assert.AreEqual(TrackingState.Tracking, got.TrackingState);
                    Assert.AreEqual(want.Position.X, got.Position.X);
                    Assert.AreEqual(want.Position.Z, got.Position.Z);
                    Assert.AreEqual(want.Orientation.W, got.Orientation.W);
                    frames++;
                }
                Assert.AreEqual(2, frames);
                Assert.IsTrue(source.Finished);
                Assert.AreEqual(1, source.BadFrames);
                StringAssert.Contains("gone.png", source.LastError);
            }
        }

        [Test]
        public void RealtimeFramesWaitForTheirTimestampsAndALoopStartsAgain()
        {
            using (var source = new SequenceFrameSource(dir, realtime: true, loop: true))
            {
                RgbdFrame frame;
                Assert.IsTrue(source.TryGetFrame(out frame), "the first frame is due at once");
                Assert.IsFalse(source.TryGetFrame(out frame), "the second is due 100 ms later");
                var clock = System.Diagnostics.Stopwatch.StartNew();
                while (!source.TryGetFrame(out frame)) System.Threading.Thread.Sleep(5);
                Assert.GreaterOrEqual(clock.ElapsedMilliseconds, 60);
                // The missing third frame is skipped and the loop comes back to the first.
                while (!source.TryGetFrame(out frame)) System.Threading.Thread.Sleep(5);
                Assert.AreEqual(3, source.Delivered);
                Assert.AreEqual(1, source.BadFrames);
                Assert.IsFalse(source.Finished);
            }
        }

        [Test]
        public void ABadSequenceIsNamedByFileAndField()
        {
            string file = Path.Combine(dir, "sequence.json");
            string good = File.ReadAllText(file);
            var cases = new[]
            {
                new[] { "{", "sequence.json: not valid JSON" },
                new[] { good.Replace("vrprop-sequence", "other"), "sequence.json: format must be 'vrprop-sequence'" },
                new[] { good.Replace("\"fx\": 622.084, ", ""), "sequence.json: intrinsics.fx is missing" },
                new[] { good.Replace("\"depth_scale_m\": 0.001", "\"depth_scale_m\": 0"), "depth_scale_m must be positive" },
                new[] { good.Replace("1765000000000000000", "-5"), "frames[0].timestamp_ns must be a non-negative integer" },
                new[] { good.Replace("\"fps\": 10, ", "\"fps\": 10, \"board\": {\"dictionary\": \"DICT_4X4_50\"}, "), "board.markers_x is missing" },
            };
            foreach (string[] c in cases)
            {
                File.WriteAllText(file, c[0]);
                var e = Assert.Throws<InvalidDataException>(() => new SequenceFrameSource(dir));
                StringAssert.Contains(c[1], e.Message);
            }
            Directory.Delete(dir, true);
            Directory.CreateDirectory(dir);
            StringAssert.Contains("missing", Assert.Throws<InvalidDataException>(() => new SequenceFrameSource(dir)).Message);
        }

        [Test]
        public void EveryTruncationOfAPngIsNamedNeverACrash()
        {
            byte[] png = File.ReadAllBytes(Golden("frame0_depth.png"));
            string file = Path.Combine(dir, "cut.png");
            int refused = 0;
            const int EndChunkBytes = 12;  // a file cut inside IEND still holds the whole image, and is read
            for (int length = 0; length < png.Length - EndChunkBytes; length += Math.Max(1, png.Length / 300))
            {
                var cut = new byte[length];
                Array.Copy(png, cut, length);
                File.WriteAllBytes(file, cut);
                var e = Assert.Throws<InvalidDataException>(() => Png.Read(file), "length " + length);
                StringAssert.Contains("cut.png", e.Message);
                refused++;
            }
            Assert.Greater(refused, 250);
        }
    }
}
