using UnityEngine;
using VRProp.Binding;
using VRProp.Protocol;

namespace VRProp.Unity
{
    /// <summary>
    /// Where VRPropBinding components read prop states: a network subscriber (VRPropSubscriber) or
    /// the in-process tracker (VRPropTracker). Sources update before bindings (execution order).
    /// </summary>
    public abstract class VRPropSource : MonoBehaviour, IPropStateSource
    {
        /// <summary>Execution order of sources: before the default (0), where bindings run.</summary>
        public const int ExecutionOrder = -100;

        /// <summary>The newest state of a prop; false when none has arrived. Main thread; allocates nothing.</summary>
        public abstract bool TryGetLatest(string propId, out PropState state);

        /// <summary>What went wrong last (opening, reading), or null: shown in the inspector and logged once.</summary>
        public string LastError { get; protected set; }

        /// <summary>Logs an error once per distinct message, so a failure repeated every frame does not flood the console.</summary>
        protected void ReportError(string message)
        {
            if (message == LastError) return;
            LastError = message;
            Debug.LogError("VRProp: " + message, this);
        }
    }
}
