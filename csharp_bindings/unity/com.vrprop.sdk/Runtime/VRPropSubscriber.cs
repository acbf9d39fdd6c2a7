using System;
using UnityEngine;
using VRProp.Protocol;
using VRProp.Transport;

namespace VRProp.Unity
{
    /// <summary>
    /// Receives prop states over zenoh from any publisher (vrprop-track, another machine's tracker)
    /// and keeps each prop's newest. Samples are queued natively and decoded here, in Update on the
    /// main thread (or, with Decode On Background Thread, on a thread of the subscriber's own that
    /// OnDisable stops); nothing runs on zenoh's threads. A failure to open is logged, never thrown.
    /// </summary>
    [AddComponentMenu("VRProp/VRProp Subscriber")]
    [DefaultExecutionOrder(ExecutionOrder)]
    [DisallowMultipleComponent]
    public sealed class VRPropSubscriber : VRPropSource
    {
        [Tooltip("Receive from this rig only (key vrprop/<rig>/**); empty: every rig.")]
        public string rig = "";
        [Tooltip("A zenoh JSON5 config file (e.g. one connecting to a router). Empty: a loopback peer on Port.")]
        public string configFile = "";
        [Tooltip("Loopback default only: the TCP port on 127.0.0.1 (vrprop-track listens on 7447).")]
        public int port = 7447;
        [Tooltip("Loopback default only: listen on Port instead of connecting to it.")]
        public bool listen;
        [Tooltip("Samples kept between frames; when full, the oldest is dropped and counted.")]
        [Min(1)] public int queueCapacity = 1024;
        [Tooltip("Decode on a background thread as samples arrive (states current even while the main thread stalls); off: decode in Update.")]
        public bool decodeOnBackgroundThread;

        private Session session;
        private PropStateSubscriber subscriber;

        /// <summary>Messages decoded so far.</summary>
        public long Messages { get { return subscriber == null ? 0 : subscriber.Messages; } }
        /// <summary>Malformed messages, counted and dropped.</summary>
        public long DecodeErrors { get { return subscriber == null ? 0 : subscriber.DecodeErrors; } }
        /// <summary>Samples dropped because the queue was full between two frames.</summary>
        public ulong Dropped { get { return subscriber == null ? 0 : subscriber.Dropped; } }
        public bool IsOpen { get { return subscriber != null; } }

        private void OnEnable()
        {
            try
            {
                var options = new SessionOptions { Port = (ushort)port, Listen = listen };
                if (!string.IsNullOrEmpty(configFile)) options.ConfigFile = configFile;
                session = new Session(options);
                subscriber = new PropStateSubscriber(session, KeyExpressions.For(rig),
                                                     decodeOnBackgroundThread ? ReceiveMode.Background : ReceiveMode.Polling, queueCapacity);
                LastError = null;
            }
            catch (Exception e)
            {
                ReportError("the subscriber could not open: " + e.Message);
                Close();
            }
        }

        private void Update()
        {
            if (subscriber == null) return;
            try
            {
                subscriber.Poll(0);
            }
            catch (Exception e)
            {
                ReportError("receiving failed: " + e.Message);
            }
        }

        private void OnDisable() { Close(); }

        private void Close()
        {
            if (subscriber != null) subscriber.Dispose();
            if (session != null) session.Dispose();
            subscriber = null;
            session = null;
        }

        public override bool TryGetLatest(string propId, out PropState state)
        {
            state = null;
            return subscriber != null && subscriber.TryGetLatest(propId, out state);
        }
    }
}
