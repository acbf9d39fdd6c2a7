// VRPropListen: a console subscriber in C#, on the same bindings a Unity project uses.
//
//   mono VRPropListen.exe [--rig R] [--prop P] [--key K] [--config zenoh.json5] [--port 7447] [--listen]
//                         [--json] [--quiet] [--count N] [--duration S] [--idle S]
//
// Prints one line per message (or JSON lines in the format of `vrprop listen --json`), then a summary
// with the decode errors, sequence gaps and publisher restarts it counted.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.Text;
using System.Threading;
using VRProp.Protocol;
using VRProp.Transport;

namespace VRProp.Samples
{
    public static class Listener
    {
        private sealed class Args
        {
            public string Rig, Prop, Key, Config;
            public ushort Port = 7447;
            public bool Listen, Json, Quiet;
            public long Count = -1;
            public double Duration = -1, Idle = -1;
        }

        public static int Main(string[] argv)
        {
            Args a;
            try { a = Parse(argv); }
            catch (ArgumentException e)
            {
                Console.Error.WriteLine("VRPropListen: " + e.Message);
                return 2;
            }
            string key = a.Key ?? KeyExpressions.For(a.Rig, a.Prop);
            var output = new BlockingQueue();
            try
            {
                using (var session = new Session(new SessionOptions { ConfigFile = a.Config, Listen = a.Listen, Port = a.Port }))
                using (var sub = new PropStateSubscriber(session, key))
                {
                    var latenciesNs = new List<long>();
                    long firstNs = 0, lastNs = 0;
                    sub.MessageReceived += m =>
                    {
                        if (firstNs == 0) firstNs = m.ReceivedUnixNs;
                        lastNs = m.ReceivedUnixNs;
                        foreach (PropState s in m.Message.Records) latenciesNs.Add(m.ReceivedUnixNs - (long)s.CaptureTimeNs);
                        if (!a.Quiet) output.Add(a.Json ? JsonLine(m) : TextLine(m));
                    };
                    sub.DecodeFailed += (k, e, detail) => output.Add(a.Json
                        ? "{\"key\":" + Str(k) + ",\"error\":" + Str(DecodeErrors.Name(e)) + ",\"detail\":" + Str(detail) + "}"
                        : k + "  DECODE ERROR " + detail);
                    if (!a.Json) Console.Error.WriteLine("listening on " + key + " (Ctrl-C to stop)");
                    Console.Error.Flush();
                    var stopAt = a.Duration > 0 ? DateTime.UtcNow.AddSeconds(a.Duration) : DateTime.MaxValue;
                    DateTime? lastArrival = null;
                    while ((a.Count < 0 || sub.Messages < a.Count) && DateTime.UtcNow < stopAt)
                    {
                        if (sub.Poll(50) == 0)
                        {
                            if (a.Idle > 0 && lastArrival.HasValue && (DateTime.UtcNow - lastArrival.Value).TotalSeconds > a.Idle) break;
                            continue;
                        }
                        lastArrival = DateTime.UtcNow;
                        string line;
                        while (output.TryTake(out line)) Console.WriteLine(line);
                        Console.Out.Flush();
                    }
                    long gaps, missing, restarts;
                    sub.SequenceTotals(out gaps, out missing, out restarts);
                    if (a.Json)
                        Console.WriteLine("{\"summary\":{\"messages\":" + sub.Messages + ",\"decode_errors\":" + sub.DecodeErrors +
                                          ",\"gaps\":" + gaps + ",\"missing\":" + missing + ",\"restarts\":" + restarts +
                                          ",\"queue_dropped\":" + sub.Dropped + ",\"latency_ms\":" + LatencyJson(latenciesNs) +
                                          ",\"receive_span_s\":" + ((lastNs - firstNs) / 1e9).ToString("R", CultureInfo.InvariantCulture) + "}}");
                    else
                        Console.Error.WriteLine(sub.Messages + " messages, " + sub.DecodeErrors + " decode errors, " + gaps +
                                                " gaps (" + missing + " missing), " + restarts + " publisher restarts, " +
                                                sub.Dropped + " dropped by a full queue; latency capture->receipt " +
                                                LatencyJson(latenciesNs));
                }
            }
            catch (VRPropException e)
            {
                Console.Error.WriteLine("VRPropListen: " + e.Message);
                return 1;
            }
            return 0;
        }

        // Median, p99 and max one-way latency (capture -> receipt in this process), nearest rank.
        private static string LatencyJson(List<long> ns)
        {
            if (ns.Count == 0) return "{\"median\":null,\"p99\":null,\"max\":null,\"samples\":0}";
            ns.Sort();
            Func<double, string> at = q => (ns[(int)Math.Round(q * (ns.Count - 1))] / 1e6).ToString("R", CultureInfo.InvariantCulture);
            return "{\"median\":" + at(0.5) + ",\"p99\":" + at(0.99) + ",\"max\":" + at(1.0) + ",\"samples\":" + ns.Count + "}";
        }

        private static Args Parse(string[] argv)
        {
            var a = new Args();
            for (int i = 0; i < argv.Length; i++)
            {
                string k = argv[i];
                Func<string> value = () =>
                {
                    if (i + 1 >= argv.Length) throw new ArgumentException("missing value after " + k);
                    return argv[++i];
                };
                switch (k)
                {
                    case "--rig": a.Rig = value(); break;
                    case "--prop": a.Prop = value(); break;
                    case "--key": a.Key = value(); break;
                    case "--config": a.Config = value(); break;
                    case "--port": a.Port = ushort.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--listen": a.Listen = true; break;
                    case "--json": a.Json = true; break;
                    case "--quiet": a.Quiet = true; break;
                    case "--count": a.Count = long.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--duration": a.Duration = double.Parse(value(), CultureInfo.InvariantCulture); break;
                    case "--idle": a.Idle = double.Parse(value(), CultureInfo.InvariantCulture); break;
                    default: throw new ArgumentException("unknown option " + k);
                }
            }
            return a;
        }

        private static string F(float v) { return ((double)v).ToString("R", CultureInfo.InvariantCulture); }
        private static string Str(string s) { return "\"" + s.Replace("\\", "\\\\").Replace("\"", "\\\"") + "\""; }
        private static string Lower(object e) { return Str(e.ToString().ToLowerInvariant()); }

        private static string Floats(params float[] v)
        {
            var sb = new StringBuilder("[");
            for (int i = 0; i < v.Length; i++) sb.Append(i > 0 ? "," : "").Append(F(v[i]));
            return sb.Append("]").ToString();
        }

        private static string Record(PropState s)
        {
            return "{\"sequence\":" + s.Sequence + ",\"capture_time_ns\":" + s.CaptureTimeNs + ",\"publish_time_ns\":" + s.PublishTimeNs +
                   ",\"prop_id\":" + Str(s.PropId) + ",\"frame\":" + Lower(s.Frame) + ",\"tracking_state\":" + Lower(s.TrackingState) +
                   ",\"position\":" + Floats(s.Position.X, s.Position.Y, s.Position.Z) +
                   ",\"orientation\":" + Floats(s.Orientation.X, s.Orientation.Y, s.Orientation.Z, s.Orientation.W) +
                   ",\"confidence\":" + F(s.Confidence) + ",\"weights\":" + Floats(s.Weights) + "}";
        }

        // The same JSON as `vrprop listen --json` (the golden vectors' message form).
        private static string JsonLine(ReceivedMessage r)
        {
            Message m = r.Message;
            string body;
            if (m.Type == MessageType.PropState) body = "{\"type\":\"prop_state\",\"record\":" + Record(m.Records[0]) + "}";
            else if (m.Type == MessageType.FrameBundle)
            {
                var parts = new List<string>();
                foreach (PropState s in m.Records) parts.Add(Record(s));
                body = "{\"type\":\"frame_bundle\",\"records\":[" + string.Join(",", parts.ToArray()) + "]}";
            }
            else
            {
                CameraPose c = m.Camera;
                body = "{\"type\":\"camera_pose\",\"pose\":{\"sequence\":" + c.Sequence + ",\"capture_time_ns\":" + c.CaptureTimeNs +
                       ",\"publish_time_ns\":" + c.PublishTimeNs + ",\"position\":" + Floats(c.Position.X, c.Position.Y, c.Position.Z) +
                       ",\"orientation\":" + Floats(c.Orientation.X, c.Orientation.Y, c.Orientation.Z, c.Orientation.W) +
                       ",\"confidence\":" + F(c.Confidence) + ",\"tracking_state\":" + Lower(c.TrackingState) + "}}";
            }
            return "{\"key\":" + Str(r.Key) + ",\"received_ns\":" + r.ReceivedUnixNs + ",\"message\":" + body + "}";
        }

        private static string TextLine(ReceivedMessage r)
        {
            var sb = new StringBuilder(r.Key);
            foreach (PropState s in r.Message.Records)
            {
                double latencyMs = (r.ReceivedUnixNs - (long)s.CaptureTimeNs) / 1e6;
                sb.AppendFormat(CultureInfo.InvariantCulture, "  {0} #{1} {2} pos=({3:+0.000;-0.000}, {4:+0.000;-0.000}, {5:+0.000;-0.000}) m  conf={6:0.00}  latency={7:0.00} ms",
                                s.PropId, s.Sequence, s.TrackingState.ToString().ToLowerInvariant(), s.Position.X, s.Position.Y, s.Position.Z,
                                s.Confidence, latencyMs);
            }
            return sb.ToString();
        }

        /// <summary>Lines produced by the subscriber's events, printed in order by the main loop.</summary>
        private sealed class BlockingQueue
        {
            private readonly Queue<string> q = new Queue<string>();
            public void Add(string s) { lock (q) q.Enqueue(s); }
            public bool TryTake(out string s)
            {
                lock (q)
                {
                    if (q.Count == 0) { s = null; return false; }
                    s = q.Dequeue();
                    return true;
                }
            }
        }
    }
}
