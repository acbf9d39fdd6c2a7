using VRProp.Protocol;

namespace VRProp.Binding
{
    /// <summary>
    /// Where a binding reads prop states: a network subscriber (PropStateSubscriber) or an
    /// in-process tracker. Read from the engine's main thread; must not allocate.
    /// </summary>
    public interface IPropStateSource
    {
        /// <summary>The newest state of a prop; false when none has arrived (or the prop is unknown).</summary>
        bool TryGetLatest(string propId, out PropState state);
    }
}
