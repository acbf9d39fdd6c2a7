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
    /// Each M is minus a proper rotation P (Camera: a half turn about y; World: x to -x, y and z swapped), and
    /// M R M^T = P R P^T, so a quaternion's vector part is mapped by P and its w kept.
    /// Allocation-free: it runs for every prop on every frame of an engine's update.
    /// </summary>
    public static class CoordinateConversion
    {
        /// <summary>A position (metres) in `frame` as a Unity position (metres).</summary>
        public static Vec3 ToUnity(Frame frame, Vec3 p)
        {
            return frame == Frame.World ? new Vec3(p.X, -p.Z, -p.Y) : new Vec3(p.X, -p.Y, p.Z);
        }

        /// <summary>An orientation (unit quaternion x, y, z, w) in `frame` as a Unity rotation (x, y, z, w), w >= 0.</summary>
        public static Quat ToUnity(Frame frame, Quat q)
        {
            double n = Math.Sqrt((double)q.X * q.X + (double)q.Y * q.Y + (double)q.Z * q.Z + (double)q.W * q.W);
            double sign = q.W < 0 ? -1 : 1;  // q and -q are one rotation; Unity's convention here is w >= 0
            double k = sign / n;
            double x = q.X * k, y = q.Y * k, z = q.Z * k, w = q.W * k;
            return frame == Frame.World ? new Quat((float)-x, (float)z, (float)y, (float)w)
                                        : new Quat((float)-x, (float)y, (float)-z, (float)w);
        }
    }
}
