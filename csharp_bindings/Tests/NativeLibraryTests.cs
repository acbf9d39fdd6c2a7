using System.IO;
using NUnit.Framework;
using VRProp;

namespace VRProp.Tests
{
    [TestFixture]
    public class NativeLibraryTests
    {
        [Test]
        public void LoadsTheNativeLibraryAndReadsTheProductVersion()
        {
            string expected = File.ReadAllLines(TestEnvironment.Repo("VERSION"))[0].Trim();
            Assert.AreEqual(expected, NativeLibrary.Version);
        }

        [Test]
        public void NativeApiVersionIsTheOneTheseBindingsTarget()
        {
            Assert.AreEqual(ApiVersion.Bindings.ToString(), NativeLibrary.ApiVersion.ToString());
            Assert.DoesNotThrow(NativeLibrary.EnsureCompatible);
        }

        [Test]
        public void BuildInfoNamesOnnxRuntimeAndZenoh()
        {
            StringAssert.Contains("onnxruntime 1.", NativeLibrary.BuildInfo);
            StringAssert.Contains("zenoh 1.10.2", NativeLibrary.BuildInfo);
        }

        [Test]
        public void ApiVersionPacksLikeTheCHeader()
        {
            var v = new ApiVersion(3, 1023, 4095);
            Assert.AreEqual((3u << 22) | (1023u << 12) | 4095u, v.Packed);
            Assert.AreEqual("3.1023.4095", v.ToString());
        }
    }
}
