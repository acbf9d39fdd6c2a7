using System;
using System.Collections.Generic;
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

        private static double[,] Matrix(Quat q)
        {
            double x = q.X, y = q.Y, z = q.Z, w = q.W, n = Math.Sqrt(x * x + y * y + z * z + w * w);
            x /= n; y /= n; z /= n; w /= n;
            return new[,]
            {
                { 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w) },
                { 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w) },
                { 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y) },
            };
        }

        [Test]
        public void EveryRotationIsTheReflectionFormulaAppliedToItsMatrix()
        {
            var frames = new Dictionary<Frame, double[,]>
            {
                { Frame.Camera, new double[,] { { 1, 0, 0 }, { 0, -1, 0 }, { 0, 0, 1 } } },
                { Frame.World, new double[,] { { 1, 0, 0 }, { 0, 0, -1 }, { 0, -1, 0 } } },
            };
            var random = new Random(7);
            foreach (KeyValuePair<Frame, double[,]> frame in frames)
            {
                double[,] m = frame.Value;
                for (int trial = 0; trial < 200; trial++)
                {
                    var q = new Quat((float)(random.NextDouble() * 2 - 1), (float)(random.NextDouble() * 2 - 1),
                                     (float)(random.NextDouble() * 2 - 1), (float)(random.NextDouble() * 2 - 1));
                    double[,] r = Matrix(q), expected = new double[3, 3];
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++)
                            for (int k = 0; k < 3; k++)
                                for (int l = 0; l < 3; l++) expected[i, j] += m[i, k] * r[k, l] * m[j, l];  // M R M^T
                    Quat u = CoordinateConversion.ToUnity(frame.Key, q);
                    Assert.GreaterOrEqual(u.W, 0f);
                    Assert.AreEqual(1.0, Math.Sqrt(u.X * u.X + u.Y * u.Y + u.Z * u.Z + u.W * u.W), 1e-6);
                    double[,] got = Matrix(u);
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++) Assert.AreEqual(expected[i, j], got[i, j], 1e-6, frame.Key + " trial " + trial);
                    Vec3 p = CoordinateConversion.ToUnity(frame.Key, new Vec3(q.X, q.Y, q.Z));
                    float[] v = { q.X, q.Y, q.Z }, pu = { p.X, p.Y, p.Z };
                    for (int i = 0; i < 3; i++) Assert.AreEqual(m[i, 0] * v[0] + m[i, 1] * v[1] + m[i, 2] * v[2], pu[i], 1e-7);
                }
            }
        }
    }
}
