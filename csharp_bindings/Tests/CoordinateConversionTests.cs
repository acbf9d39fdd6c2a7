using System;
using NUnit.Framework;
using VRProp.Protocol;

namespace VRProp.Tests
{
    /// <summary>Golden poses worked out by hand from the frames' definitions (protocol/README.md §4).</summary>
    [TestFixture]
    public class CoordinateConversionTests
    {
        private const float H = 0.70710678f;

        private static void AreEqual(Quat expected, Quat actual)
        {
            Assert.AreEqual(expected.X, actual.X, 1e-6, "x");
            Assert.AreEqual(expected.Y, actual.Y, 1e-6, "y");
            Assert.AreEqual(expected.Z, actual.Z, 1e-6, "z");
            Assert.AreEqual(expected.W, actual.W, 1e-6, "w");
        }

        [Test]
        public void CameraPositionFlipsYOnly()
        {
            Vec3 p = CoordinateConversion.ToUnity(Frame.Camera, new Vec3(0.1f, 0.2f, 0.6f));
            Assert.AreEqual(new[] { 0.1f, -0.2f, 0.6f }, new[] { p.X, p.Y, p.Z });
        }

        [Test]
        public void CameraRollRightToDownBecomesUnityMinus90AboutZ()
        {
            // OpenCV: +90 deg about the optical axis takes x (right) to y (down). In Unity, right to
            // down is Quaternion.Euler(0, 0, -90) = (0, 0, -0.7071, 0.7071).
            AreEqual(new Quat(0, 0, -H, H), CoordinateConversion.ToUnity(Frame.Camera, new Quat(0, 0, H, H)));
        }

        [Test]
        public void CameraRotationsKeepTheClosedForm()
        {
            var q = new Quat(0.1f, -0.2f, 0.3f, 0.92736184f);
            AreEqual(new Quat(-0.1f, -0.2f, -0.3f, 0.92736184f), CoordinateConversion.ToUnity(Frame.Camera, q));
        }

        [Test]
        public void WorldPositionAboveTheTableIsUnityUp()
        {
            // 30 cm above the board (world z = -0.3), 0.2 m down its rows (world y = 0.2).
            Vec3 p = CoordinateConversion.ToUnity(Frame.World, new Vec3(0.1f, 0.2f, -0.3f));
            Assert.AreEqual(0.1f, p.X, 1e-7);
            Assert.AreEqual(0.3f, p.Y, 1e-7);
            Assert.AreEqual(-0.2f, p.Z, 1e-7);
        }

        [Test]
        public void WorldYawIsAUnityRotationAboutY()
        {
            // +90 deg about world z takes world x to world y, i.e. Unity x to Unity -z, which in Unity
            // is Quaternion.Euler(0, 90, 0) = (0, 0.7071, 0, 0.7071).
            AreEqual(new Quat(0, H, 0, H), CoordinateConversion.ToUnity(Frame.World, new Quat(0, 0, H, H)));
        }

        [Test]
        public void IdentityStaysIdentityAndHalfTurnsSurvive()
        {
            AreEqual(new Quat(0, 0, 0, 1), CoordinateConversion.ToUnity(Frame.World, new Quat(0, 0, 0, 1)));
            Quat q = CoordinateConversion.ToUnity(Frame.Camera, new Quat(1, 0, 0, 0));  // 180 deg about x
            Assert.AreEqual(1.0, Math.Abs(q.X), 1e-6);   // still a half turn about x: flipping y keeps the x axis, and a half turn equals its reverse
            Assert.AreEqual(0.0, q.Y, 1e-6);
            Assert.AreEqual(0.0, q.Z, 1e-6);
            Assert.AreEqual(0.0, q.W, 1e-6);
        }
    }
}
