using System;
using System.Collections.Generic;
using NUnit.Framework;
using VRProp.Binding;
using VRProp.Protocol;

namespace VRProp.Tests
{
    /// <summary>PropBinding: weights by name, poses in Unity's axes, what happens when a prop is lost, no allocation per frame.</summary>
    [TestFixture]
    public class BindingTests
    {
        private sealed class Source : IPropStateSource
        {
            public readonly Dictionary<string, PropState> States = new Dictionary<string, PropState>();
            public bool TryGetLatest(string propId, out PropState state) { return States.TryGetValue(propId, out state); }
        }

        private sealed class Target : IPoseTarget, IBlendShapeTarget
        {
            public readonly List<string> Names;
            public readonly float[] Weights;
            public Vec3 Position;
            public Quat Rotation;
            public Frame Frame;
            public float Opacity = -1;
            public int Poses, WeightCalls;

            public Target(params string[] names) { Names = new List<string>(names); Weights = new float[names.Length]; }
            public int BlendShapeIndex(string name) { return Names.IndexOf(name); }
            public void SetBlendShapeWeight(int index, float weight) { Weights[index] = weight; WeightCalls++; }
            public void SetOpacity(float opacity) { Opacity = opacity; }

            public void SetPose(Frame frame, Vec3 position, Quat rotation, bool applyPosition, bool applyRotation)
            {
                Frame = frame;
                if (applyPosition) Position = position;
                if (applyRotation) Rotation = rotation;
                Poses++;
            }
        }

        private static PropState State(ulong captureNs, float x, params float[] weights)
        {
            return new PropState
            {
                PropId = "pizza", CaptureTimeNs = captureNs, Position = new Vec3(x, 0.2f, -0.3f), Orientation = new Quat(0, 0, 0, 1),
                Frame = Frame.World, TrackingState = TrackingState.Tracking, Confidence = 0.9f, Weights = weights,
            };
        }

        [Test]
        public void WeightsReachTheEnginesBlendShapesByNameScaledTo100()
        {
            var target = new Target("droop", "other", "fold");  // the engine's own order, and a shape the bundle lacks
            var binding = new PropBinding("pizza", new[] { "fold", "droop" }, target, target);
            var source = new Source();
            source.States["pizza"] = State(1, 0.1f, 0.25f, 0.75f);
            Assert.AreEqual(BindingStatus.Following, binding.Update(source, 0.016f));
            Assert.AreEqual(75f, target.Weights[0], 1e-4);
            Assert.AreEqual(0f, target.Weights[1]);
            Assert.AreEqual(25f, target.Weights[2], 1e-4);
            Assert.AreEqual(0, binding.MissingBlendShapes);
            source.States["pizza"] = State(2, 0.1f, 1.5f, -0.5f);  // out of range: clamped to 0-1
            binding.Update(source, 0.016f);
            Assert.AreEqual(0f, target.Weights[0]);
            Assert.AreEqual(100f, target.Weights[2], 1e-4);
        }

        [Test]
        public void ABlendShapeTheMeshLacksIsWarnedOnceAndTheRestApplied()
        {
            var warnings = new List<string>();
            var target = new Target("fold");
            var binding = new PropBinding("pizza", new[] { "fold", "droop" }, target, target, null, warnings.Add);
            var source = new Source();
            for (ulong t = 1; t <= 5; t++)
            {
                source.States["pizza"] = State(t, 0, 0.5f, 0.5f);
                binding.Update(source, 0.016f);
            }
            Assert.AreEqual(1, warnings.Count);
            StringAssert.Contains("no blend shape 'droop'", warnings[0]);
            Assert.AreEqual(1, binding.MissingBlendShapes);
            Assert.AreEqual(50f, target.Weights[0], 1e-4);
            Assert.AreEqual(5, target.WeightCalls);
        }

        [Test]
        public void AnUnknownPropTouchesNothingAndFewerWeightsThanShapesIsNotAnError()
        {
            var target = new Target("fold", "droop");
            var binding = new PropBinding("sponge", new[] { "fold", "droop" }, target, target);
            var source = new Source();
            source.States["pizza"] = State(1, 0.1f, 0.5f, 0.5f);
            Assert.AreEqual(BindingStatus.NeverSeen, binding.Update(source, 0.016f));
            Assert.AreEqual(BindingStatus.NeverSeen, binding.Update(null, 0.016f));
            Assert.AreEqual(0, target.Poses + target.WeightCalls);

            var pizza = new PropBinding("pizza", new[] { "fold", "droop" }, target, target);
            source.States["pizza"] = State(2, 0.1f, 0.5f);  // a state with one weight
            Assert.AreEqual(BindingStatus.Following, pizza.Update(source, 0.016f));
            Assert.AreEqual(50f, target.Weights[0], 1e-4);
            Assert.AreEqual(0f, target.Weights[1]);
        }

        [Test]
        public void ThePoseArrivesInUnitysAxesInTheFrameItWasMeasuredIn()
        {
            var target = new Target();
            var binding = new PropBinding("pizza", new string[0], target, null);
            var source = new Source();
            source.States["pizza"] = State(1, 0.1f);
            binding.Update(source, 0.016f);
            Assert.AreEqual(Frame.World, target.Frame);
            Assert.AreEqual(0.1f, target.Position.X, 1e-7);
            Assert.AreEqual(0.3f, target.Position.Y, 1e-7);   // 30 cm above the board
            Assert.AreEqual(-0.2f, target.Position.Z, 1e-7);
            Assert.AreEqual(1f, target.Rotation.W, 1e-7);
            Assert.AreEqual(1f, target.Opacity);

            PropState camera = State(2, 0.1f);
            camera.Frame = Frame.Camera;
            source.States["pizza"] = camera;
            binding.Update(source, 0.016f);
            Assert.AreEqual(Frame.Camera, target.Frame);
            Assert.AreEqual(-0.2f, target.Position.Y, 1e-7);  // camera y down becomes Unity y up
        }

        [Test]
        public void PositionRotationAndWeightsCanEachBeLeftAlone()
        {
            var target = new Target("fold", "droop");
            var options = new PropBindingOptions { ApplyPosition = false, ApplyWeights = false };
            var binding = new PropBinding("pizza", new[] { "fold", "droop" }, target, target, options);
            var source = new Source();
            PropState s = State(1, 0.1f, 1, 1);
            s.Orientation = new Quat(0, 0, 0.70710678f, 0.70710678f);
            source.States["pizza"] = s;
            binding.Update(source, 0.016f);
            Assert.AreEqual(0f, target.Position.X);
            Assert.AreEqual(0.70710678f, target.Rotation.Y, 1e-6);
            Assert.AreEqual(0, target.WeightCalls);
        }

        [Test]
        public void ALostPropIsHeldHiddenOrFadedAndSnapsBackWhenFound()
        {
            foreach (LostBehaviour behaviour in new[] { LostBehaviour.Hold, LostBehaviour.Hide, LostBehaviour.Fade })
            {
                var target = new Target();
                var binding = new PropBinding("pizza", new string[0], target, null,
                                              new PropBindingOptions { WhenLost = behaviour, FadeSeconds = 0.4f, SmoothingSeconds = 1 });
                var source = new Source();
                source.States["pizza"] = State(1, 0.1f);
                binding.Update(source, 0.1f);
                PropState lost = State(2, 0.5f);
                lost.TrackingState = TrackingState.Lost;
                source.States["pizza"] = lost;
                Assert.AreEqual(BindingStatus.Lost, binding.Update(source, 0.1f));
                Assert.AreEqual(0.1f, target.Position.X, 1e-6, behaviour + ": a lost state's pose is not applied");
                float expected = behaviour == LostBehaviour.Hold ? 1 : behaviour == LostBehaviour.Hide ? 0 : 0.75f;
                Assert.AreEqual(expected, target.Opacity, 1e-6, behaviour.ToString());
                binding.Update(source, 0.2f);
                Assert.AreEqual(behaviour == LostBehaviour.Fade ? 0.25f : expected, target.Opacity, 1e-6, behaviour.ToString());

                source.States["pizza"] = State(3, 0.5f);
                Assert.AreEqual(BindingStatus.Following, binding.Update(source, 0.1f));
                Assert.AreEqual(1f, target.Opacity);
                // Held (still shown), the object glides; hidden or faded, it reappears where the prop is.
                if (behaviour == LostBehaviour.Hold) Assert.Less(target.Position.X, 0.2f, "smoothed toward 0.5");
                else Assert.AreEqual(0.5f, target.Position.X, 1e-6, behaviour.ToString());
            }
        }

        [Test]
        public void NoNewStateForStaleSecondsCountsAsLost()
        {
            var target = new Target();
            var binding = new PropBinding("pizza", new string[0], target, null, new PropBindingOptions { StaleSeconds = 0.25f, WhenLost = LostBehaviour.Hide });
            var source = new Source();
            source.States["pizza"] = State(1, 0.1f);
            Assert.AreEqual(BindingStatus.Following, binding.Update(source, 0.1f));
            Assert.AreEqual(BindingStatus.Following, binding.Update(source, 0.1f));
            Assert.AreEqual(BindingStatus.Following, binding.Update(source, 0.1f));
            Assert.AreEqual(BindingStatus.Lost, binding.Update(source, 0.1f));
            Assert.AreEqual(0f, target.Opacity);
        }

        [Test]
        public void SmoothingMovesByTheExponentialStepOfItsTimeConstant()
        {
            var target = new Target("fold", "droop");
            var binding = new PropBinding("pizza", new[] { "fold", "droop" }, target, target, new PropBindingOptions { SmoothingSeconds = 0.1f });
            var source = new Source();
            source.States["pizza"] = State(1, 0, 0, 0);
            binding.Update(source, 0.1f);
            source.States["pizza"] = State(2, 1, 1, 0);
            binding.Update(source, 0.1f);
            double step = 1 - Math.Exp(-1);
            Assert.AreEqual(step, target.Position.X, 1e-6);
            Assert.AreEqual(100 * step, target.Weights[0], 1e-4);
        }

        [Test]
        public void UpdateAllocatesNothing()
        {
            var target = new Target("fold", "droop");
            var binding = new PropBinding("pizza", new[] { "fold", "droop" }, target, target, new PropBindingOptions { SmoothingSeconds = 0.05f });
            var source = new Source();
            var states = new PropState[8];
            for (int i = 0; i < states.Length; i++) states[i] = State((ulong)i + 1, 0.01f * i, 0.1f * i, 0.05f * i);
            source.States["pizza"] = states[0];
            binding.Update(source, 0.016f);  // first call: JIT and first-use work
            long before = GC.GetAllocatedBytesForCurrentThread();
            for (int frame = 0; frame < 10000; frame++)
            {
                source.States["pizza"] = states[frame % states.Length];
                binding.Update(source, 0.016f);
            }
            Assert.AreEqual(0, GC.GetAllocatedBytesForCurrentThread() - before);
            Assert.AreEqual(10001, target.Poses);
        }
    }
}
