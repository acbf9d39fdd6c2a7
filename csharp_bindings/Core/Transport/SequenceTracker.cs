namespace VRProp.Transport
{
    /// <summary>
    /// Follows one stream's sequence numbers (+1 per published state): a jump forward is a gap
    /// (messages lost), a step back means the publisher restarted.
    /// </summary>
    public sealed class SequenceTracker
    {
        private ulong expected;
        private bool started;

        public long Gaps { get; private set; }
        public long Missing { get; private set; }
        public long Restarts { get; private set; }

        public void See(ulong sequence)
        {
            if (started)
            {
                if (sequence > expected) { Gaps++; Missing += (long)(sequence - expected); }
                else if (sequence < expected) Restarts++;
            }
            started = true;
            expected = sequence + 1;
        }
    }
}
