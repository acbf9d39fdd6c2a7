using System;
using VRProp.Protocol;

namespace VRProp
{
    /// <summary>
    /// The one conversion from protocol poses to Unity's frame (left-handed, x right, y up, z forward).
    /// Protocol frames (protocol/README.md §4): Camera is OpenCV's (x right, y down, z forward);
    /// World is the ArUco board frame at the board centre (x along columns, y down the rows, z into the
    /// board), so "up" off the table is -z. A conversion is p' = M p and R' = M R M^T with
    ///   Camera: M = diag(1, -1, 1)                       (flip y)
    ///   World:  M = [[1,0,0],[0,0,-1],[0,-1,0]]           (Unity y = -z, Unity z = -y)
    /// Both M are reflections (det -1), as a right-handed frame becomes a left-handed one.
    /// </summary>
    public static class CoordinateConversion
    {
        private static readonly double[,] CameraM = { { 1, 0, 0 }, { 0, -1, 0 }, { 0, 0, 1 } };
        private static readonly double[,] WorldM = { { 1, 0, 0 }, { 0, 0, -1 }, { 0, -1, 0 } };

        private static double[,] M(Frame frame) { return frame == Frame.World ? WorldM : CameraM; }

        /// <summary>A position (metres) in `frame` as a Unity position (metres).</summary>
        public static Vec3 ToUnity(Frame frame, Vec3 p)
        {
            double[,] m = M(frame);
            double[] v = { p.X, p.Y, p.Z };
            var r = new double[3];
            for (int i = 0; i < 3; i++) r[i] = m[i, 0] * v[0] + m[i, 1] * v[1] + m[i, 2] * v[2];
            return new Vec3((float)r[0], (float)r[1], (float)r[2]);
        }

        /// <summary>An orientation (unit quaternion x, y, z, w) in `frame` as a Unity rotation (x, y, z, w).</summary>
        public static Quat ToUnity(Frame frame, Quat q)
        {
            double[,] m = M(frame), r = ToMatrix(q), mr = new double[3, 3], res = new double[3, 3];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    for (int k = 0; k < 3; k++) mr[i, j] += m[i, k] * r[k, j];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    for (int k = 0; k < 3; k++) res[i, j] += mr[i, k] * m[j, k];  // M R M^T
            return FromMatrix(res);
        }

        internal static double[,] ToMatrix(Quat q)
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

        // Shepperd's method: numerically safe for every rotation; returns w >= 0.
        internal static Quat FromMatrix(double[,] m)
        {
            double t = m[0, 0] + m[1, 1] + m[2, 2], x, y, z, w;
            if (t > 0)
            {
                double s = Math.Sqrt(t + 1) * 2;
                w = s / 4; x = (m[2, 1] - m[1, 2]) / s; y = (m[0, 2] - m[2, 0]) / s; z = (m[1, 0] - m[0, 1]) / s;
            }
            else if (m[0, 0] > m[1, 1] && m[0, 0] > m[2, 2])
            {
                double s = Math.Sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2]) * 2;
                w = (m[2, 1] - m[1, 2]) / s; x = s / 4; y = (m[0, 1] + m[1, 0]) / s; z = (m[0, 2] + m[2, 0]) / s;
            }
            else if (m[1, 1] > m[2, 2])
            {
                double s = Math.Sqrt(1 + m[1, 1] - m[0, 0] - m[2, 2]) * 2;
                w = (m[0, 2] - m[2, 0]) / s; x = (m[0, 1] + m[1, 0]) / s; y = s / 4; z = (m[1, 2] + m[2, 1]) / s;
            }
            else
            {
                double s = Math.Sqrt(1 + m[2, 2] - m[0, 0] - m[1, 1]) * 2;
                w = (m[1, 0] - m[0, 1]) / s; x = (m[0, 2] + m[2, 0]) / s; y = (m[1, 2] + m[2, 1]) / s; z = s / 4;
            }
            if (w < 0) { x = -x; y = -y; z = -z; w = -w; }
            return new Quat((float)x, (float)y, (float)z, (float)w);
        }
    }
}
