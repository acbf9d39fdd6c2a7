using System;
using System.Collections.Generic;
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

    /// <summary>
    /// Subscribes to VRProp messages, decodes them with the managed decoder, counts decode errors,
    /// sequence gaps and publisher restarts, and keeps the latest state of every prop. Call Poll
    /// from one thread (a game loop's Update): events are raised there; the counters and
    /// TryGetLatest may be read from any thread.
    /// </summary>
    public sealed class PropStateSubscriber : IPropStateSource, IDisposable
    {
        private readonly object gate = new object();
        private readonly Dictionary<string, PropState> latest = new Dictionary<string, PropState>();
        private readonly Dictionary<string, SequenceTracker> sequences = new Dictionary<string, SequenceTracker>();
        private readonly Dictionary<string, long> errorsByRule = new Dictionary<string, long>();
        private readonly Subscriber subscriber;
        private long messages, decodeErrors;

        /// <summary>Raised in Poll for every decoded message.</summary>
        public event Action<ReceivedMessage> MessageReceived;

        /// <summary>Raised in Poll for every message that failed to decode (key, error, detail).</summary>
        public event Action<string, DecodeError, string> DecodeFailed;

        public PropStateSubscriber(Session session, string keyExpr, int queueCapacity = 1024)
        {
            subscriber = new Subscriber(session, keyExpr, queueCapacity);
        }

        /// <summary>
        /// Handles every queued sample, waiting up to timeoutMs for the first. Returns how many
        /// samples it handled (decoded or not).
        /// </summary>
        public int Poll(int timeoutMs)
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
        /// <summary>Samples lost because Poll was not called often enough for the queue's capacity.</summary>
        public ulong Dropped { get { return subscriber.Dropped; } }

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

        public void Dispose() { subscriber.Dispose(); }
    }
}
