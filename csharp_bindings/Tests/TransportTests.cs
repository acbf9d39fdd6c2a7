using System;
using System.Diagnostics;
using System.IO;
using NUnit.Framework;
using VRProp.Protocol;
using VRProp.Transport;

namespace VRProp.Tests
{
    /// <summary>The C# transport against the native scripted publisher, in another process.</summary>
    [TestFixture]
    public class TransportTests
    {
        private const int MostArrive = 90;  // percent of a fast publisher's messages that must arrive (see below)

        private static Process StartPublisher(ushort port, int frames, int rate = 500)
        {
            string exe = TestEnvironment.Repo(Path.Combine("build", "native", "bin", "vrprop_scripted_publisher"));
            Assert.That(File.Exists(exe), exe + " is missing: run make build");
            var psi = new ProcessStartInfo(exe, "--connect --port " + port + " --props cup,pizza:2 --count " + frames + " --rate " + rate)
            {
                UseShellExecute = false,
                RedirectStandardError = true,
            };
            return Process.Start(psi);
        }

        [Test]
        public void ReceivesEveryMessageOfThePublisherAndKeepsTheLatestState()
        {
            ushort port = TestEnvironment.FreePort();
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
            using (var session = new Session(new SessionOptions { Listen = true, Port = TestEnvironment.FreePort() }))
            using (var sub = new PropStateSubscriber(session, "vrprop/**"))
            {
                Assert.AreEqual(0, sub.Poll(0));
                Assert.AreEqual(0, sub.Messages);
            }
        }


        [Test]
        public void BackgroundModeKeepsTheLatestStatesWithoutPollingAndStopsItsThreadOnDispose()
        {
            ushort port = TestEnvironment.FreePort();
            const int frames = 40;
            PropStateSubscriber sub;
            using (var session = new Session(new SessionOptions { Listen = true, Port = port }))
            {
                using (sub = new PropStateSubscriber(session, "vrprop/lab/**", ReceiveMode.Background))
                {
                    int events = 0, mainThread = System.Threading.Thread.CurrentThread.ManagedThreadId, onMain = 0;
                    sub.MessageReceived += m =>
                    {
                        System.Threading.Interlocked.Increment(ref events);
                        if (System.Threading.Thread.CurrentThread.ManagedThreadId == mainThread) onMain++;
                    };
                    using (Process pub = StartPublisher(port, frames, 500))
                    {
                        var deadline = DateTime.UtcNow.AddSeconds(30);
                        while (sub.Messages < frames * 3 && DateTime.UtcNow < deadline) System.Threading.Thread.Sleep(10);
                        Assert.That(pub.WaitForExit(30000), "publisher did not finish");
                        Assert.AreEqual(0, pub.ExitCode, pub.StandardError.ReadToEnd());
                    }
                    Assert.AreEqual(frames * 3, sub.Messages);
                    Assert.AreEqual(frames * 3, events);
                    Assert.AreEqual(0, onMain, "background mode decodes on its own thread");
                    Assert.AreEqual(0, sub.Poll(0), "Poll has nothing to do in background mode");
                    PropState pizza;
                    Assert.That(sub.TryGetLatest("pizza", out pizza));
                    Assert.AreEqual((ulong)(frames - 1), pizza.Sequence);
                    Assert.AreEqual(0, sub.DecodeErrors);
                    Assert.AreEqual(0, sub.HandlerErrors);
                    Assert.IsTrue(sub.IsReceiving);
                }
                Assert.IsFalse(sub.IsReceiving, "Dispose ends the receiving thread");
            }
        }

        [Test]
        public void TenThousandMessagesWhileTheMainThreadReadsWithoutAllocating()
        {
            ushort port = TestEnvironment.FreePort();
            const int frames = 3334;  // x3 messages (two states and a bundle) = 10 002
            using (var session = new Session(new SessionOptions { Listen = true, Port = port }))
            using (var sub = new PropStateSubscriber(session, "vrprop/lab/**", ReceiveMode.Background))
            {
                int thrown = 0;
                sub.MessageReceived += m => { if (m.Message.Records.Length == 2 && ++thrown % 100 == 0) throw new InvalidOperationException("a handler's bug"); };
                PropState s;
                sub.TryGetLatest("pizza", out s);  // first use: JIT
                long reads = 0, found = 0, allocated = 0;
                using (Process pub = StartPublisher(port, frames, 1000))
                {
                    var deadline = DateTime.UtcNow.AddSeconds(60);
                    DateTime settled = DateTime.MaxValue;  // the publisher gone and nothing more arriving
                    long seen = -1;
                    while (sub.Messages < frames * 3 && DateTime.UtcNow < deadline && DateTime.UtcNow < settled)
                    {
                        if (pub.HasExited && sub.Messages != seen) { seen = sub.Messages; settled = DateTime.UtcNow.AddMilliseconds(500); }
                        long before = GC.GetAllocatedBytesForCurrentThread();
                        for (int i = 0; i < 1000; i++)
                        {
                            reads++;
                            if (sub.TryGetLatest("pizza", out s) && s.Weights.Length == 2) found++;
                        }
                        allocated += GC.GetAllocatedBytesForCurrentThread() - before;
                        System.Threading.Thread.Sleep(1);
                    }
                    Assert.That(pub.WaitForExit(30000), "publisher did not finish");
                }
                long gaps, missing, restarts;
                sub.SequenceTotals(out gaps, out missing, out restarts);
                // zenoh's publisher drops under congestion (CongestionControl::Drop); a loss is never silent:
                // it shows as a gap (a lost frame bundle counts once per prop it carried). How much it drops
                // depends on the machine's load (none in most runs; 5.9 % seen once in a CI run on a 2-core machine), so the
                // share is only bounded loosely here: the accounting above is what must hold.
                Assert.GreaterOrEqual(missing, frames * 3 - sub.Messages, "every message lost is counted missing");
                Assert.GreaterOrEqual(sub.Messages, frames * 3 * MostArrive / 100, "most messages arrive at 1000 frames a second");
                Assert.AreEqual(0UL, sub.Dropped, "the subscriber's own queue never overflowed: its thread kept up");
                Assert.AreEqual(0, sub.DecodeErrors);
                Assert.AreEqual(thrown / 100, sub.HandlerErrors, "a throwing handler is counted, and the subscriber goes on");
                Assert.Greater(thrown, 3000);
                Assert.Greater(found, 0);
                Assert.AreEqual(0, allocated, reads + " reads of the latest state allocated nothing on the main thread");
            }
        }
    }
}
