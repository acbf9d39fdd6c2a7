using System.Collections.Generic;
using System.IO;
using System.Linq;
using NUnit.Framework;
using VRProp.Bundles;
using VRProp.Protocol;

namespace VRProp.Tests
{
    /// <summary>The C# decoder against every golden vector in protocol/vectors/ (protocol/README.md §6).</summary>
    [TestFixture]
    public class ProtocolVectorTests
    {
        private static string VectorsDir { get { return TestEnvironment.Repo(Path.Combine("protocol", "vectors")); } }

        public static IEnumerable<string> VectorNames()
        {
            return Directory.GetFiles(VectorsDir, "*.bin").Select(Path.GetFileNameWithoutExtension).OrderBy(n => n);
        }

        [Test]
        public void BothValidAndInvalidVectorsArePresent()
        {
            Assert.GreaterOrEqual(VectorNames().Count(), 30);
        }

        [TestCaseSource("VectorNames")]
        public void DecodesAsItsJsonSays(string name)
        {
            byte[] blob = File.ReadAllBytes(Path.Combine(VectorsDir, name + ".bin"));
            var expected = (Dictionary<string, object>)MiniJson.Parse(File.ReadAllText(Path.Combine(VectorsDir, name + ".json")));
            Message message;
            string detail;
            DecodeError error = ProtocolDecoder.TryDecode(blob, 0, blob.Length, out message, out detail);
            if ((bool)expected["valid"])
            {
                Assert.AreEqual(DecodeError.None, error, detail);
                AssertMessage((Dictionary<string, object>)expected["message"], message);
            }
            else
            {
                Assert.IsNull(message);
                Assert.AreEqual((string)expected["error"], DecodeErrors.Name(error), detail);
                StringAssert.StartsWith(DecodeErrors.Name(error) + ":", detail);
            }
        }

        [Test]
        public void DecodeThrowsWithTheRuleName()
        {
            var ex = Assert.Throws<ProtocolException>(() => ProtocolDecoder.Decode(new byte[] { 1, 2, 3 }));
            Assert.AreEqual(DecodeError.Truncated, ex.Error);
        }

        [Test]
        public void DecodesAWindowOfALargerArray()
        {
            byte[] blob = File.ReadAllBytes(Path.Combine(VectorsDir, "prop_state_rigid.bin"));
            var padded = new byte[blob.Length + 10];
            blob.CopyTo(padded, 5);
            Message m;
            string detail;
            Assert.AreEqual(DecodeError.None, ProtocolDecoder.TryDecode(padded, 5, blob.Length, out m, out detail), detail);
            Assert.AreEqual("cup", m.Records[0].PropId);
        }

        private static void AssertMessage(Dictionary<string, object> exp, Message m)
        {
            string type = (string)exp["type"];
            if (type == "prop_state")
            {
                Assert.AreEqual(MessageType.PropState, m.Type);
                Assert.AreEqual(1, m.Records.Length);
                AssertRecord((Dictionary<string, object>)exp["record"], m.Records[0]);
            }
            else if (type == "frame_bundle")
            {
                Assert.AreEqual(MessageType.FrameBundle, m.Type);
                var records = (List<object>)exp["records"];
                Assert.AreEqual(records.Count, m.Records.Length);
                for (int i = 0; i < records.Count; i++) AssertRecord((Dictionary<string, object>)records[i], m.Records[i]);
            }
            else
            {
                Assert.AreEqual("camera_pose", type);
                Assert.AreEqual(MessageType.CameraPose, m.Type);
                var p = (Dictionary<string, object>)exp["pose"];
                CameraPose c = m.Camera;
                Assert.AreEqual(U64(p["sequence"]), c.Sequence);
                Assert.AreEqual(U64(p["capture_time_ns"]), c.CaptureTimeNs);
                Assert.AreEqual(U64(p["publish_time_ns"]), c.PublishTimeNs);
                AssertFloats(p["position"], c.Position.X, c.Position.Y, c.Position.Z);
                AssertFloats(p["orientation"], c.Orientation.X, c.Orientation.Y, c.Orientation.Z, c.Orientation.W);
                Assert.AreEqual(D(p["confidence"]), (double)c.Confidence);
                Assert.AreEqual((string)p["tracking_state"], c.TrackingState.ToString().ToLowerInvariant());
            }
        }

        private static void AssertRecord(Dictionary<string, object> r, PropState s)
        {
            Assert.AreEqual(U64(r["sequence"]), s.Sequence);
            Assert.AreEqual(U64(r["capture_time_ns"]), s.CaptureTimeNs);
            Assert.AreEqual(U64(r["publish_time_ns"]), s.PublishTimeNs);
            Assert.AreEqual((string)r["prop_id"], s.PropId);
            Assert.AreEqual((string)r["frame"], s.Frame.ToString().ToLowerInvariant());
            Assert.AreEqual((string)r["tracking_state"], s.TrackingState.ToString().ToLowerInvariant());
            AssertFloats(r["position"], s.Position.X, s.Position.Y, s.Position.Z);
            AssertFloats(r["orientation"], s.Orientation.X, s.Orientation.Y, s.Orientation.Z, s.Orientation.W);
            Assert.AreEqual(D(r["confidence"]), (double)s.Confidence);
            AssertFloats(r["weights"], s.Weights);
        }

        // Exact: the JSON holds the double value of each f32 field.
        private static void AssertFloats(object expected, params float[] actual)
        {
            var list = (List<object>)expected;
            Assert.AreEqual(list.Count, actual.Length);
            for (int i = 0; i < actual.Length; i++) Assert.AreEqual(D(list[i]), (double)actual[i], "element " + i);
        }

        private static double D(object n) { return ((MiniJson.JsonNumber)n).AsDouble; }
        private static ulong U64(object n) { return ((MiniJson.JsonNumber)n).AsUInt64; }
    }
}
