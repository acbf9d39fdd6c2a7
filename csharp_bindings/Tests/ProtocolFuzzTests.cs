using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using NUnit.Framework;
using VRProp.Protocol;

namespace VRProp.Tests
{
    /// <summary>
    /// The C# decoder survives mangled and hostile input: a DecodeError or a message that holds the
    /// spec's invariants, never an exception. VRP_FUZZ_ITERATIONS overrides the count.
    /// </summary>
    [TestFixture]
    public class ProtocolFuzzTests
    {
        private static readonly byte[] Boundary = { 0x00, 0x01, 0x7F, 0x80, 0xFE, 0xFF };

        private static List<byte> Mutate(Random rng, byte[][] corpus)
        {
            var m = new List<byte>(corpus[rng.Next(corpus.Length)]);
            int rounds = rng.Next(1, 5);
            for (int r = 0; r < rounds; r++)
            {
                switch (rng.Next(7))
                {
                    case 0: if (m.Count > 0) { int i = rng.Next(m.Count); m[i] = (byte)(m[i] ^ (1 << rng.Next(8))); } break;
                    case 1: if (m.Count > 0) m[rng.Next(m.Count)] = Boundary[rng.Next(Boundary.Length)]; break;
                    case 2: if (m.Count > 0) m[rng.Next(m.Count)] = (byte)rng.Next(256); break;
                    case 3: { int cut = rng.Next(m.Count + 1); m.RemoveRange(cut, m.Count - cut); break; }
                    case 4: { int n = rng.Next(16); for (int k = 0; k < n; k++) m.Add((byte)rng.Next(256)); break; }
                    case 5:
                        if (m.Count >= 4)
                        {
                            int at = rng.Next(m.Count - 3), width = rng.Next(2) == 0 ? 2 : 4;
                            uint v = rng.Next(2) == 0 ? (uint)rng.Next() : 0xFFFFFFFFu >> rng.Next(32);
                            for (int k = 0; k < width; k++) m[at + k] = (byte)(v >> (8 * k));
                        }
                        break;
                    default:
                    {
                        byte[] other = corpus[rng.Next(corpus.Length)];
                        int cut = rng.Next(m.Count + 1), from = rng.Next(other.Length + 1);
                        m.RemoveRange(cut, m.Count - cut);
                        m.AddRange(other.Skip(from));
                        break;
                    }
                }
            }
            return m;
        }

        [Test]
        public void MutatedVectorsNeverBreakTheDecoder()
        {
            string env = Environment.GetEnvironmentVariable("VRP_FUZZ_ITERATIONS");
            int n = string.IsNullOrEmpty(env) ? 100000 : int.Parse(env);
            byte[][] corpus = Directory.GetFiles(TestEnvironment.Repo(Path.Combine("protocol", "vectors")), "*.bin")
                                       .OrderBy(p => p).Select(File.ReadAllBytes).ToArray();
            var rng = new Random(0x5652504D);
            int accepted = 0, rejected = 0, cameras = 0, records = 0;
            for (int i = 0; i < n; i++)
            {
                byte[] data = Mutate(rng, corpus).ToArray();
                Message m;
                string detail;
                DecodeError e = ProtocolDecoder.TryDecode(data, 0, data.Length, out m, out detail);
                if (e != DecodeError.None)
                {
                    Assert.IsNull(m);
                    StringAssert.StartsWith(DecodeErrors.Name(e) + ":", detail);
                    rejected++;
                    continue;
                }
                if (m.Camera != null)
                {
                    AssertStateInvariants(m.Camera.Position, m.Camera.Orientation, m.Camera.Confidence);
                    cameras++;
                }
                foreach (PropState s in m.Records ?? new PropState[0])
                {
                    AssertStateInvariants(s.Position, s.Orientation, s.Confidence);
                    Assert.That(s.Weights.All(w => w >= 0 && w <= 1));
                    Assert.That(s.PropId.Length >= 1 && s.PropId.Length <= 64);
                    records++;
                }
                accepted++;
            }
            Assert.Greater(rejected, n / 2);
            Assert.Greater(accepted, 0);
            Assert.Greater(cameras, 0, "mutated camera poses must reach the invariants too");
            Assert.Greater(records, 0, "mutated prop states must reach the record rules too");
        }

        // What a PropState record and a CameraPose both hold (protocol/README.md §5's value rules).
        private static void AssertStateInvariants(Vec3 p, Quat q, float confidence)
        {
            Assert.That(!float.IsNaN(p.X) && !float.IsInfinity(p.X) && !float.IsNaN(p.Y) && !float.IsInfinity(p.Y) &&
                        !float.IsNaN(p.Z) && !float.IsInfinity(p.Z));
            double norm = Math.Sqrt((double)q.X * q.X + (double)q.Y * q.Y + (double)q.Z * q.Z + (double)q.W * q.W);
            Assert.LessOrEqual(Math.Abs(norm - 1), ProtocolDecoder.QuaternionTolerance);
            Assert.That(confidence >= 0 && confidence <= 1);
        }
    }
}
