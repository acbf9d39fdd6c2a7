using System;
using System.Diagnostics;
using System.IO;
using System.Reflection;
using NUnit.Framework;
using UnityEngine;
using VRProp.Binding;
using VRProp.Protocol;
using VRProp.Tests;
using VRProp.Unity;

namespace VRProp.Unity.Tests
{
    /// <summary>
    /// The Unity package's components driven as Unity would drive them (OnEnable, Update, LateUpdate),
    /// against the test-only UnityEngine stand-in: a skinned mesh follows a prop published by another
    /// process, and one tracked in process from a recorded sequence.
    /// </summary>
    [TestFixture]
    public class UnityComponentTests
    {
        // Unity calls its messages (OnEnable, Update, ...) whatever their access; so do these tests.
        private static void Send(object component, string message)
        {
            MethodInfo m = component.GetType().GetMethod(message, BindingFlags.Instance | BindingFlags.Public | BindingFlags.NonPublic);
            Assert.IsNotNull(m, component.GetType().Name + " has no " + message);
            m.Invoke(component, null);
        }

        private sealed class FixedSource : VRPropSource
        {
            public PropState State;
            public override bool TryGetLatest(string propId, out PropState state)
            {
                state = State != null && State.PropId == propId ? State : null;
                return state != null;
            }
        }

        // A prop object as the bundle importer makes it: a root with the binding and a child skinned mesh.
        private static VRPropBinding PropObject(string propId, string[] bundleShapes, params string[] meshShapes)
        {
            var root = new GameObject(propId);
            var child = new GameObject("mesh");
            root.AdoptChild(child);
            var renderer = child.AddComponent<SkinnedMeshRenderer>();
            renderer.sharedMesh = new Mesh();
            renderer.sharedMesh.blendShapeNames.AddRange(meshShapes);
            renderer.sharedMaterial = new Material();
            renderer.sharedMaterial.colors["_Color"] = new Color(1, 0, 0, 1);
            var binding = root.AddComponent<VRPropBinding>();
            binding.propId = propId;
            binding.blendShapes = bundleShapes;
            return binding;
        }

        private static PropState Pizza(ulong captureNs, TrackingState tracking = TrackingState.Tracking)
        {
            return new PropState
            {
                PropId = "pizza", CaptureTimeNs = captureNs, Frame = Protocol.Frame.World, TrackingState = tracking,
                Position = new Vec3(0.1f, 0.2f, -0.3f), Orientation = new Quat(0.70710678f, 0, 0, 0.70710678f), Weights = new[] { 0.25f, 0.5f },
            };
        }

        [Test]
        public void ABoundObjectTakesThePoseUnderItsAnchorAndTheWeightsByName()
        {
            var source = new GameObject("source").AddComponent<FixedSource>();
            source.State = Pizza(1);
            VRPropBinding binding = PropObject("pizza", new[] { "fold", "droop" }, "droop", "fold");
            var board = new GameObject("board").transform;
            board.localPosition = new Vector3(1, 0, 2);
            board.localRotation = new Quaternion(0, 0.70710678f, 0, 0.70710678f);  // 90 deg about Unity's up
            binding.source = source;
            binding.worldAnchor = board;
            Send(binding, "OnEnable");
            Send(binding, "LateUpdate");

            Assert.AreEqual(BindingStatus.Following, binding.Status);
            Vec3 local = CoordinateConversion.ToUnity(Protocol.Frame.World, source.State.Position);   // (0.1, 0.3, -0.2)
            Vector3 expected = board.TransformPoint(new Vector3(local.X, local.Y, local.Z));
            Vector3 got = binding.transform.position;
            Assert.AreEqual(expected.x, got.x, 1e-5);
            Assert.AreEqual(expected.y, got.y, 1e-5);
            Assert.AreEqual(expected.z, got.z, 1e-5);
            Assert.AreEqual(1 - 0.2f, got.x, 1e-5, "turned a quarter about up: local -z lands on world -x");
            Quat q = CoordinateConversion.ToUnity(Protocol.Frame.World, source.State.Orientation);
            Quaternion want = board.rotation * new Quaternion(q.X, q.Y, q.Z, q.W), rotation = binding.transform.rotation;
            Assert.AreEqual(Math.Abs(want.x * rotation.x + want.y * rotation.y + want.z * rotation.z + want.w * rotation.w), 1.0, 1e-5,
                            "the anchor's rotation, then the prop's");
            var renderer = binding.GetComponentInChildren<SkinnedMeshRenderer>();
            Assert.AreEqual(25f, renderer.GetBlendShapeWeight(1), 1e-4, "fold");
            Assert.AreEqual(50f, renderer.GetBlendShapeWeight(0), 1e-4, "droop");
        }

        [Test]
        public void ALostPropIsHiddenAndAMissingBlendShapeWarnedOnce()
        {
            var source = new GameObject("source").AddComponent<FixedSource>();
            source.State = Pizza(1);
            VRPropBinding binding = PropObject("pizza", new[] { "fold", "droop" }, "fold");
            binding.source = source;
            binding.whenLost = LostBehaviour.Hide;
            UnityEngine.Debug.logged.Clear();
            Send(binding, "OnEnable");
            Send(binding, "LateUpdate");
            var renderer = binding.GetComponentInChildren<SkinnedMeshRenderer>();
            Assert.IsTrue(renderer.enabled);
            source.State = Pizza(2, TrackingState.Lost);
            Send(binding, "LateUpdate");
            Send(binding, "LateUpdate");
            Assert.AreEqual(BindingStatus.Lost, binding.Status);
            Assert.IsFalse(renderer.enabled);
            Assert.AreEqual(1, UnityEngine.Debug.logged.FindAll(l => l.Contains("no blend shape 'droop'")).Count);
            source.State = Pizza(3);
            Send(binding, "LateUpdate");
            Assert.IsTrue(renderer.enabled);
        }

        [Test]
        public void AFadingPropLowersItsMaterialsAlphaBeforeHiding()
        {
            var source = new GameObject("source").AddComponent<FixedSource>();
            source.State = Pizza(1);
            VRPropBinding binding = PropObject("pizza", new string[0]);
            binding.source = source;
            binding.whenLost = LostBehaviour.Fade;
            binding.fadeSeconds = 4 * Time.deltaTime;
            Send(binding, "OnEnable");
            Send(binding, "LateUpdate");
            source.State = Pizza(2, TrackingState.Lost);
            Send(binding, "LateUpdate");
            var renderer = binding.GetComponentInChildren<SkinnedMeshRenderer>();
            var block = new MaterialPropertyBlock();
            renderer.GetPropertyBlock(block);
            Assert.AreEqual(0.75f, block.colors["_Color"].a, 1e-4);
            for (int i = 0; i < 3; i++) Send(binding, "LateUpdate");
            Assert.IsFalse(renderer.enabled);
        }

        [Test]
        public void ASkinnedMeshFollowsAPropPublishedByAnotherProcess([Values(false, true)] bool backgroundThread)
        {
            ushort port = TestEnvironment.FreePort();
            var subscriber = new GameObject("vrprop").AddComponent<VRPropSubscriber>();
            subscriber.decodeOnBackgroundThread = backgroundThread;
            subscriber.listen = true;
            subscriber.port = port;
            subscriber.rig = "lab";
            Send(subscriber, "OnEnable");
            Assert.IsTrue(subscriber.IsOpen, subscriber.LastError);
            VRPropBinding binding = PropObject("pizza", new[] { "fold", "droop" }, "fold", "droop");
            binding.source = subscriber;
            Send(binding, "OnEnable");
            const int frames = 40;
            string exe = TestEnvironment.Repo(Path.Combine("build", "native", "bin", "vrprop_scripted_publisher"));
            var psi = new ProcessStartInfo(exe, "--connect --port " + port + " --props cup,pizza:2 --count " + frames + " --rate 200")
            {
                UseShellExecute = false, RedirectStandardError = true,
            };
            try
            {
                using (Process publisher = Process.Start(psi))
                {
                    var deadline = DateTime.UtcNow.AddSeconds(30);
                    while (subscriber.Messages < frames * 3 && DateTime.UtcNow < deadline)
                    {
                        Send(subscriber, "Update");
                        Send(binding, "LateUpdate");
                        System.Threading.Thread.Sleep(5);
                    }
                    Assert.IsTrue(publisher.WaitForExit(30000), "the publisher did not finish");
                    Assert.AreEqual(0, publisher.ExitCode, publisher.StandardError.ReadToEnd());
                }
                Send(binding, "LateUpdate");
                Assert.AreEqual(frames * 3, subscriber.Messages);
                Assert.AreEqual(0, subscriber.DecodeErrors);
                PropState pizza;
                Assert.IsTrue(subscriber.TryGetLatest("pizza", out pizza));
                Assert.AreEqual(BindingStatus.Following, binding.Status);
                Vec3 p = CoordinateConversion.ToUnity(pizza.Frame, pizza.Position);
                Assert.AreEqual(p.X, binding.transform.localPosition.x, 1e-6);
                Assert.AreEqual(p.Y, binding.transform.localPosition.y, 1e-6);
                var renderer = binding.GetComponentInChildren<SkinnedMeshRenderer>();
                Assert.AreEqual(100 * pizza.Weights[0], renderer.GetBlendShapeWeight(0), 1e-3);
                Assert.AreEqual(100 * pizza.Weights[1], renderer.GetBlendShapeWeight(1), 1e-3);
            }
            finally
            {
                Send(subscriber, "OnDisable");
            }
            Assert.IsFalse(subscriber.IsOpen);
        }

        [Test]
        public void ASubscriberThatCannotOpenSaysWhyAndThrowsNothing()
        {
            var subscriber = new GameObject("vrprop").AddComponent<VRPropSubscriber>();
            subscriber.configFile = "/nonexistent/zenoh.json5";
            Send(subscriber, "OnEnable");
            Send(subscriber, "Update");
            Assert.IsFalse(subscriber.IsOpen);
            StringAssert.Contains("could not open", subscriber.LastError);
            PropState s;
            Assert.IsFalse(subscriber.TryGetLatest("pizza", out s));
        }

        [Test]
        public void ATrackerWithoutAFrameSourceOrWithABadBundleSaysWhy()
        {
            var tracker = new GameObject("vrprop").AddComponent<VRPropTracker>();
            Send(tracker, "OnEnable");
            Assert.IsFalse(tracker.IsRunning);
            StringAssert.Contains("no frame source", tracker.LastError);
        }

        [Test]
        public void APropTrackedInProcessFromARecordedSequenceMovesItsObject()
        {
            string golden = TestEnvironment.Repo("native_plugin/tests/data/tracking/box/").Replace("\\", "/");
            string dir = Path.Combine(Path.GetTempPath(), "vrprop_unity_sequence_" + Guid.NewGuid().ToString("N"));
            Directory.CreateDirectory(dir);
            File.WriteAllText(Path.Combine(dir, "sequence.json"),
                "{\"format\": \"vrprop-sequence\", \"format_version\": 1, \"intrinsics\": {\"fx\": 622.084, \"fy\": 622.154, " +
                "\"cx\": 426.034, \"cy\": 245.07, \"width\": 848, \"height\": 480}, \"depth_scale_m\": 0.001, " +
                "\"props\": [{\"name\": \"box\", \"bundle\": \"" + TestEnvironment.Repo("samples/props/box").Replace("\\", "/") + "\"}], " +
                "\"frames\": [{\"index\": 0, \"timestamp_ns\": 0, \"color\": \"" + golden + "frame0_color.png\", \"depth\": \"" + golden + "frame0_depth.png\"}]}");
            var host = new GameObject("vrprop");
            var sequence = host.AddComponent<VRPropSequenceSource>();
            sequence.sequenceFolder = dir;  // absolute: used as it is, not under StreamingAssets
            sequence.realtime = false;
            sequence.loop = false;
            var tracker = host.AddComponent<VRPropTracker>();
            tracker.frameSource = sequence;
            tracker.asyncMode = false;
            tracker.smoothingWindow = 1;
            VRPropBinding binding = PropObject("box", new string[0]);
            binding.source = tracker;
            try
            {
                Send(tracker, "OnEnable");
                Assert.IsTrue(tracker.IsRunning, tracker.LastError);
                Send(binding, "OnEnable");
                Send(tracker, "Update");
                Send(binding, "LateUpdate");
                Assert.AreEqual(1UL, tracker.Counts.Processed);
                PropState box;
                Assert.IsTrue(tracker.TryGetLatest("box", out box));
                Assert.AreEqual(TrackingState.Tracking, box.TrackingState);
                Assert.AreEqual(Protocol.Frame.Camera, box.Frame, "no board in this frame: camera-frame poses");
                Assert.AreEqual(BindingStatus.Following, binding.Status);
                Vec3 p = CoordinateConversion.ToUnity(Protocol.Frame.Camera, box.Position);
                Assert.AreEqual(p.Z, binding.transform.localPosition.z, 1e-6);
                Assert.Greater(p.Z, 0.2f, "in front of the camera");
                Send(tracker, "Update");  // the sequence is over: nothing new, nothing thrown
                Assert.IsNull(tracker.LastError);
            }
            finally
            {
                Send(tracker, "OnDisable");
                Directory.Delete(dir, true);
            }
        }
    }
}
