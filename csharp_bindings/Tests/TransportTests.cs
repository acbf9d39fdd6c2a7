using System;
using System.Diagnostics;
using System.IO;
using System.Net;
using System.Net.Sockets;
using NUnit.Framework;
using VRProp.Protocol;
using VRProp.Transport;

namespace VRProp.Tests
{
    /// <summary>The C# transport against the native scripted publisher, in another process.</summary>
    [TestFixture]
    public class TransportTests
    {
        private static ushort FreePort()
        {
            var l = new TcpListener(IPAddress.Loopback, 0);
            l.Start();
            int port = ((IPEndPoint)l.LocalEndpoint).Port;
            l.Stop();
            return (ushort)port;
        }

        private static Process StartPublisher(ushort port, int frames)
        {
            string exe = TestPaths.Repo(Path.Combine("build", "native", "bin", "vrprop_scripted_publisher"));
            Assert.That(File.Exists(exe), exe + " is missing: run make build");
            var psi = new ProcessStartInfo(exe, "--connect --port " + port + " --props cup,pizza:2 --count " + frames + " --rate 500")
            {
                UseShellExecute = false,
                RedirectStandardError = true,
            };
            return Process.Start(psi);
        }

        [Test]
        public void ReceivesEveryMessageOfThePublisherAndKeepsTheLatestState()
        {
            ushort port = FreePort();
            const int frames = 50;
            using (var session = new Session(new SessionOptions { Listen = true, Port = port }))
            using (var sub = new PropStateSubscriber(session, "vrprop/lab/**"))
            {
                int events = 0;
                sub.MessageReceived += m => events++;
                using (Process pub = StartPublisher(port, frames))
                {
                    var deadline = DateTime.UtcNow.AddSeconds(30);
                    while (sub.Messages < frames * 3 && DateTime.UtcNow < deadline) sub.Poll(50);
                    Assert.That(pub.WaitForExit(30000), "publisher did not finish");
                    Assert.AreEqual(0, pub.ExitCode, pub.StandardError.ReadToEnd());
                }
                Assert.AreEqual(frames * 3, sub.Messages);
                Assert.AreEqual(frames * 3, events, "one event per message, raised in Poll");
                Assert.AreEqual(0, sub.DecodeErrors);
                long gaps, missing, restarts;
                sub.SequenceTotals(out gaps, out missing, out restarts);
                Assert.AreEqual(0, gaps);
                Assert.AreEqual(0, restarts);
                PropState pizza;
                Assert.That(sub.TryGetLatest("pizza", out pizza));
                Assert.AreEqual((ulong)(frames - 1), pizza.Sequence);
                Assert.AreEqual(2, pizza.Weights.Length);
                Assert.AreEqual(Frame.World, pizza.Frame);
                PropState none;
                Assert.IsFalse(sub.TryGetLatest("sponge", out none));
            }
        }

        [Test]
        public void ABadConfigIsAVRPropExceptionWithTheNativeMessage()
        {
            var ex = Assert.Throws<VRPropException>(() => new Session(new SessionOptions { ConfigJson5 = "{ mode: 'peer', oops" }));
            Assert.AreEqual("VRP_ERROR_INVALID_ARGUMENT", ex.StatusName);
            StringAssert.Contains("invalid zenoh config", ex.Message);
            ex = Assert.Throws<VRPropException>(() => new Session(new SessionOptions { ConfigFile = "/nonexistent/zenoh.json5" }));
            Assert.AreEqual("VRP_ERROR_IO", ex.StatusName);
        }

        [Test]
        public void PollingAnEmptySubscriberReturnsAtOnce()
        {
            using (var session = new Session(new SessionOptions { Listen = true, Port = FreePort() }))
            using (var sub = new PropStateSubscriber(session, "vrprop/**"))
            {
                Assert.AreEqual(0, sub.Poll(0));
                Assert.AreEqual(0, sub.Messages);
            }
        }
    }
}
