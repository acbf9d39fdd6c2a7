using System;
using System.Collections.Generic;
using System.Threading;
using VRProp.Binding;
using VRProp.Protocol;

namespace VRProp.Transport
{
    /// <summary>One decoded message as a PropStateSubscriber hands it over.</summary>
    public sealed class ReceivedMessage
    {
        public string Key;
        public long ReceivedUnixNs;
        public Message Message;
    }

    /// <summary>How a PropStateSubscriber receives.</summary>
    public enum ReceiveMode
    {
        /// <summary>Samples queue natively; Poll decodes them on the caller's thread and raises the events there.</summary>
        Polling,
        /// <summary>
        /// A background thread of this subscriber decodes samples as they arrive, so the latest
        /// states stay current without anyone polling; the events are raised on that thread (touch
        /// no engine objects there). Managed code never runs on zenoh's own threads: under Mono a
        /// process whose native threads entered the runtime never exits, and Unity reloads its
        /// scripting domain under them. Dispose stops the thread.
        /// </summary>
        Background,
    }

    /// <summary>
    /// Subscribes to VRProp messages, decodes them with the managed decoder, counts decode errors,
    /// sequence gaps and publisher restarts, and keeps the latest state of every prop. Polling mode:
    /// call Poll from one thread (a game loop's Update), where the events are raised. Background mode:
    /// nothing to call. In both the counters and TryGetLatest may be read from any thread, and
    /// TryGetLatest allocates nothing (a state, once handed out, is never changed: treat it as read-only).
    /// </summary>
    public sealed class PropStateSubscriber : IPropStateSource, IDisposable
    {
        private readonly object gate = new object();
        private readonly Dictionary<string, PropState> latest = new Dictionary<string, PropState>();
        private readonly Dictionary<string, SequenceTracker> sequences = new Dictionary<string, SequenceTracker>();
        private readonly Dictionary<string, long> errorsByRule = new Dictionary<string, long>();
        private readonly Subscriber subscriber;
        private readonly Thread receiver;   // background mode
        private volatile bool stopping;
        private long handlerErrors;
        private const int ReceiveWaitMs = 50;     // how long the background thread waits for a sample before checking for Dispose
        private const int StopTimeoutMs = 2000;   // Dispose waits this long for the thread to leave
        private long messages, decodeErrors;

        /// <summary>Raised for every decoded message: in Poll (polling mode) or on the receiving thread (background mode).</summary>
        public event Action<ReceivedMessage> MessageReceived;

        /// <summary>Raised, as MessageReceived, for every message that failed to decode (key, error, detail).</summary>
        public event Action<string, DecodeError, string> DecodeFailed;

        public PropStateSubscriber(Session session, string keyExpr, int queueCapacity = 1024)
            : this(session, keyExpr, ReceiveMode.Polling, queueCapacity) { }

        /// <param name="session">the session; it stays open while this subscriber exists</param>
        /// <param name="keyExpr">a zenoh key expression, e.g. "vrprop/lab/**"</param>
        /// <param name="mode">Polling (decode in Poll, on the caller's thread) or Background (on a thread of its own, as samples arrive)</param>
        /// <param name="queueCapacity">samples kept natively until taken (the oldest dropped, and counted, when full)</param>
        public PropStateSubscriber(Session session, string keyExpr, ReceiveMode mode, int queueCapacity = 1024)
        {
            Mode = mode;
            subscriber = new Subscriber(session, keyExpr, queueCapacity);
            if (mode != ReceiveMode.Background) return;
            receiver = new Thread(ReceiveUntilDisposed) { IsBackground = true, Name = "VRProp receive " + keyExpr };
            receiver.Start();
        }

        public ReceiveMode Mode { get; private set; }

        /// <summary>Background mode: whether the receiving thread is still running (it ends at Dispose).</summary>
        public bool IsReceiving { get { return receiver != null && receiver.IsAlive; } }

        private void ReceiveUntilDisposed()
        {
            while (!stopping)
            {
                try
                {
                    Take(ReceiveWaitMs);
                }
                catch (ObjectDisposedException)
                {
                    return;
                }
                catch (Exception)
                {
                    Interlocked.Increment(ref handlerErrors);  // a handler's exception; the thread goes on
                }
            }
        }

        /// <summary>
        /// Handles every queued sample, waiting up to timeoutMs for the first. Returns how many
        /// samples it handled (decoded or not).
        /// </summary>
        public int Poll(int timeoutMs)
        {
            if (receiver != null) return 0;  // background mode: samples are handled as they come
            return Take(timeoutMs);
        }

        private int Take(int timeoutMs)
        {
            int n = 0;
            string key;
            byte[] payload;
            int length;
            long receivedNs;
            while (subscriber.TryTake(n == 0 ? timeoutMs : 0, out key, out payload, out length, out receivedNs))
            {
                Handle(key, payload, length, receivedNs);
                n++;
            }
            return n;
        }

        private void Handle(string key, byte[] payload, int length, long receivedNs)
        {
            Message m;
            string detail;
            DecodeError e = ProtocolDecoder.TryDecode(payload, 0, length, out m, out detail);
            if (e != DecodeError.None)
            {
                lock (gate)
                {
                    decodeErrors++;
                    string rule = VRProp.Protocol.DecodeErrors.Name(e);
                    long n;
                    errorsByRule.TryGetValue(rule, out n);
                    errorsByRule[rule] = n + 1;
                }
                var failed = DecodeFailed;
                if (failed != null) failed(key, e, detail);
                return;
            }
            lock (gate)
            {
                messages++;
                if (m.Type == MessageType.CameraPose) Track(key, m.Camera.Sequence);
                foreach (PropState s in m.Records)
                {
                    Track(key + "#" + s.PropId, s.Sequence);
                    PropState prev;
                    if (!latest.TryGetValue(s.PropId, out prev) || prev.CaptureTimeNs <= s.CaptureTimeNs) latest[s.PropId] = s;
                }
            }
            var received = MessageReceived;
            if (received != null) received(new ReceivedMessage { Key = key, ReceivedUnixNs = receivedNs, Message = m });
        }

        private void Track(string stream, ulong sequence)
        {
            SequenceTracker t;
            if (!sequences.TryGetValue(stream, out t)) sequences[stream] = t = new SequenceTracker();
            t.See(sequence);
        }

        /// <summary>The newest state of a prop (by capture time), if any arrived.</summary>
        public bool TryGetLatest(string propId, out PropState state)
        {
            lock (gate) return latest.TryGetValue(propId, out state);
        }

        public long Messages { get { lock (gate) return messages; } }
        public long DecodeErrors { get { lock (gate) return decodeErrors; } }
        /// <summary>Samples lost because Poll was not called often enough for the queue's capacity (polling mode).</summary>
        public ulong Dropped { get { return subscriber.Dropped; } }

        /// <summary>Background mode: exceptions thrown by MessageReceived/DecodeFailed handlers, caught and counted.</summary>
        public long HandlerErrors { get { return Interlocked.Read(ref handlerErrors); } }

        /// <summary>Totals over every stream: gaps, missing messages, restarts.</summary>
        public void SequenceTotals(out long gaps, out long missing, out long restarts)
        {
            gaps = missing = restarts = 0;
            lock (gate)
            {
                foreach (SequenceTracker t in sequences.Values) { gaps += t.Gaps; missing += t.Missing; restarts += t.Restarts; }
            }
        }

        /// <summary>Decode errors by the spec's rule name.</summary>
        public Dictionary<string, long> ErrorsByRule()
        {
            lock (gate) return new Dictionary<string, long>(errorsByRule);
        }

        /// <summary>Stops the background thread (if any), then undeclares the subscriber.</summary>
        public void Dispose()
        {
            stopping = true;
            if (receiver != null && receiver != Thread.CurrentThread) receiver.Join(StopTimeoutMs);
            subscriber.Dispose();
        }
    }
}
