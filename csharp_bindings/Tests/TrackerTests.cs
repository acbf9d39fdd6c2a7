using System;
using System.Collections.Generic;
using System.IO;
using System.Runtime.InteropServices;
using NUnit.Framework;
using VRProp.Bundles;
using VRProp.Frames;
using VRProp.Protocol;
using VRProp.Tracking;

namespace VRProp.Tests
{
    /// <summary>The native tracker from C#: the golden frames tracked as the reference tracked them, bad input refused with the native status, handles released once.</summary>
    [TestFixture]
    public class TrackerTests
    {
        private static string Golden(string file) { return TestEnvironment.Repo(Path.Combine("native_plugin", "tests", "data", "tracking", "box", file)); }
        private static string Bundle(string prop) { return TestEnvironment.Repo(Path.Combine("samples", "props", prop)); }

        private static Tracker BoxTracker(Action<TrackerOptions> change = null)
        {
            var o = new TrackerOptions { BundlePaths = new[] { Bundle("box") } };
            if (change != null) change(o);
            return new Tracker(o);
        }

        [Test]
        public void TheGoldenBoxFrameIsTrackedWhereTheReferenceTrackedIt()
        {
            Png color = Png.Read(Golden("frame0_color.png")), depth = Png.Read(Golden("frame0_depth.png"));
            Assert.AreEqual(3, color.Channels);
            var golden = (Dictionary<string, object>)MiniJson.Parse(File.ReadAllText(Golden("golden.json")));
            var frame = (Dictionary<string, object>)((List<object>)golden["frames"])[0];
            var t = (List<object>)((Dictionary<string, object>)((Dictionary<string, object>)frame["refine"])["result"])["t"];
            using (Tracker tracker = BoxTracker())
            {
                Assert.AreEqual(1, tracker.PropCount);
                Assert.AreEqual("box", tracker.PropId(0));
                tracker.ProcessFrame(color.Pixels, PixelFormat.Rgb8, depth.Samples16(), 0.001f, 42);
                PropState s = tracker.GetResult(0);
                Assert.AreEqual(TrackingState.Tracking, s.TrackingState);
                Assert.AreEqual(Frame.Camera, s.Frame);
                Assert.AreEqual(42UL, s.CaptureTimeNs);
                double[] want = { D(t[0]), D(t[1]), D(t[2]) };
                Assert.AreEqual(want[0], s.Position.X, 0.002);
                Assert.AreEqual(want[1], s.Position.Y, 0.002);
                Assert.AreEqual(want[2], s.Position.Z, 0.002);
                Assert.Greater(s.Confidence, 0.5f);
                Assert.Greater(tracker.GetTimings(0).TotalMs, 0f);
                Detection d = tracker.GetDetection(0);
                Assert.Greater(d.SegmentedPixels, 1000);
                Assert.IsTrue(d.Refined);
                Assert.AreEqual(1UL, tracker.Counts.Processed);
            }
        }

        [Test]
        public void ArraysTooShortAreRefusedBeforeNativeCodeReadsThem()
        {
            using (Tracker tracker = BoxTracker())
            {
                var ex = Assert.Throws<ArgumentException>(() => tracker.ProcessFrame(new byte[100], PixelFormat.Rgb8, new ushort[848 * 480], 0.001f, 1));
                StringAssert.Contains("color holds 100 bytes", ex.Message);
                ex = Assert.Throws<ArgumentException>(() => tracker.ProcessFrame(new byte[848 * 480 * 3], PixelFormat.Rgb8, new ushort[10], 0.001f, 1));
                StringAssert.Contains("depth holds 10 values", ex.Message);
                Assert.AreEqual(0UL, tracker.Counts.Bad);
            }
        }

        [Test]
        public void ABadFrameIsTheNativeStatusCountedAndTheTrackerGoesOn()
        {
            using (Tracker tracker = BoxTracker())
            {
                var ex = Assert.Throws<VRPropException>(() => tracker.ProcessFrame(IntPtr.Zero, PixelFormat.Rgb8, 0, IntPtr.Zero, DepthFormat.U16, 0, 0.001f, 1));
                Assert.AreEqual(-10, ex.Status);
                Assert.AreEqual("VRP_ERROR_BAD_FRAME", ex.StatusName);
                StringAssert.Contains("color is NULL", ex.Message);
                Assert.AreEqual(1UL, tracker.Counts.Bad);
                tracker.ProcessFrame(new byte[848 * 480 * 3], PixelFormat.Bgr8, new ushort[848 * 480], 0.001f, 2);  // empty: lost, not an error
                Assert.AreEqual(TrackingState.Lost, tracker.GetResult(0).TrackingState);
                Assert.AreEqual(1UL, tracker.Counts.Processed);
            }
        }

        [Test]
        public void ABadBundleOrOptionIsTheNativeStatusNamingIt()
        {
            var ex = Assert.Throws<VRPropException>(() => new Tracker(new TrackerOptions { BundlePaths = new[] { Bundle("no-such-prop") } }));
            Assert.AreEqual("VRP_ERROR_BAD_BUNDLE", ex.StatusName);
            StringAssert.Contains("no-such-prop", ex.Message);
            ex = Assert.Throws<VRPropException>(() => BoxTracker(o => o.SmoothingWindow = 0));
            StringAssert.Contains("smoothing_window", ex.Message);
            ex = Assert.Throws<VRPropException>(() => BoxTracker(o => o.Board = new BoardOptions { Dictionary = "DICT_BOGUS" }));
            StringAssert.Contains("DICT_BOGUS", ex.Message);
            ex = Assert.Throws<VRPropException>(() => BoxTracker(o => o.PropThreads = 0));
            StringAssert.Contains("prop_threads", ex.Message);
            Assert.Throws<ArgumentException>(() => new Tracker(new TrackerOptions()));
        }

        [Test]
        public void TheCameraPoseNeedsABoard()
        {
            using (Tracker plain = BoxTracker())
            {
                var ex = Assert.Throws<VRPropException>(() => plain.GetCameraPose());
                StringAssert.Contains("no board", ex.Message);
            }
            using (Tracker withBoard = BoxTracker(o => o.Board = new BoardOptions()))
            {
                withBoard.ProcessFrame(new byte[848 * 480 * 3], PixelFormat.Rgb8, new float[848 * 480], 5);
                CameraPose p = withBoard.GetCameraPose();
                Assert.AreEqual(TrackingState.Lost, p.TrackingState);   // nothing of the board in a black frame
                Assert.AreEqual(5UL, p.CaptureTimeNs);
            }
        }

        [Test]
        public void HandlesAreReleasedOnceFromDisposeOrTheFinaliser()
        {
            Tracker t = BoxTracker();
            t.Dispose();
            t.Dispose();
            Assert.Throws<ObjectDisposedException>(() => t.GetResult(0));
            Abandon();
            GC.Collect();
            GC.WaitForPendingFinalizers();   // the abandoned tracker's handle is destroyed here, once
        }

        private static void Abandon() { BoxTracker(); }

        [Test]
        public void TheBindingsAreTheLibrarysVersionStructsIncluded()
        {
            Assert.DoesNotThrow(NativeLibrary.EnsureCompatible);   // it compares each options struct's size with the library's
        }

        private static double D(object n) { return ((MiniJson.JsonNumber)n).AsDouble; }

        [Test]
        public void AHeadsetPoseAndTheExtrinsicGiveTheCameraPose()
        {
            Png color = Png.Read(Golden("frame0_color.png")), depth = Png.Read(Golden("frame0_depth.png"));
            const float H = 0.70710678f;
            var extrinsic = new Pose(new Vec3(0, 0, 0.1f), new Quat(0, 0, 0, 1));              // 10 cm ahead of the headset
            var headset = new Pose(new Vec3(1, 2, 3), new Quat(0, H, 0, H));                   // turned a quarter about y
            using (Tracker tracker = BoxTracker(o => o.HeadsetToCamera = extrinsic))
            {
                Assert.Throws<VRPropException>(() => tracker.GetCameraPose(), "no board and no headset pose yet");
                GCHandle c = GCHandle.Alloc(color.Pixels, GCHandleType.Pinned), d = GCHandle.Alloc(depth.Samples16(), GCHandleType.Pinned);
                try
                {
                    tracker.ProcessFrame(new RgbdFrame
                    {
                        Color = c.AddrOfPinnedObject(), ColorFormat = PixelFormat.Rgb8, Depth = d.AddrOfPinnedObject(),
                        DepthFormat = DepthFormat.U16, DepthScale = 0.001f, CaptureTimeNs = 7, HeadsetPose = headset,
                    });
                    CameraPose camera = tracker.GetCameraPose();
                    Assert.AreEqual(TrackingState.Tracking, camera.TrackingState);
                    Assert.AreEqual(1.1f, camera.Position.X, 1e-5, "the quarter turn takes the camera's 10 cm forward (z) to x");
                    Assert.AreEqual(2f, camera.Position.Y, 1e-5);
                    Assert.AreEqual(3f, camera.Position.Z, 1e-5);
                    Assert.AreEqual(Frame.World, tracker.GetResult(0).Frame);
                    var bad = new Pose(new Vec3(0, 0, 0), new Quat(0, 0, 0, 2));
                    var ex = Assert.Throws<VRPropException>(() => tracker.ProcessFrame(c.AddrOfPinnedObject(), PixelFormat.Rgb8, 0, d.AddrOfPinnedObject(),
                                                                                       DepthFormat.U16, 0, 0.001f, 8, bad));
                    Assert.AreEqual("VRP_ERROR_BAD_FRAME", ex.StatusName);
                    StringAssert.Contains("headset_pose.orientation", ex.Message);
                }
                finally
                {
                    c.Free();
                    d.Free();
                }
            }
        }
    }
}
