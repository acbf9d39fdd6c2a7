using System.Text;
using UnityEngine;
using VRProp.Binding;
using VRProp.Unity;

namespace VRProp.Samples
{
    /// <summary>An on-screen line per bound prop: following or lost, and what the source has counted.</summary>
    [AddComponentMenu("VRProp/Samples/Props Demo Status")]
    public sealed class PropsDemoStatus : MonoBehaviour
    {
        public VRPropSource source;
        public VRPropBinding[] bindings = new VRPropBinding[0];
        private readonly StringBuilder text = new StringBuilder();

        private void OnGUI()
        {
            text.Length = 0;
            var subscriber = source as VRPropSubscriber;
            if (subscriber != null) text.Append("messages ").Append(subscriber.Messages).Append(", malformed ").Append(subscriber.DecodeErrors).Append('\n');
            var tracker = source as VRPropTracker;
            if (tracker != null) text.Append("frames tracked ").Append(tracker.Counts.Processed).Append(", dropped ").Append(tracker.Counts.Dropped).Append('\n');
            if (source != null && source.LastError != null) text.Append(source.LastError).Append('\n');
            foreach (VRPropBinding b in bindings)
                if (b != null) text.Append(b.propId).Append(": ").Append(b.Status == BindingStatus.Following ? "following" : b.Status.ToString().ToLowerInvariant()).Append('\n');
            GUI.Label(new Rect(10, 10, 600, 400), text.ToString());
        }
    }
}
