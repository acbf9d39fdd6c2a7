namespace VRProp.Transport
{
    /// <summary>The key expressions a subscriber uses (protocol/README.md, key expressions).</summary>
    public static class KeyExpressions
    {
        /// <summary>
        /// Every VRProp message of a rig, or of every rig (rig null or empty); with a prop id, that
        /// prop's states only.
        /// </summary>
        public static string For(string rig, string prop = null)
        {
            bool anyRig = string.IsNullOrEmpty(rig);
            if (string.IsNullOrEmpty(prop)) return anyRig ? "vrprop/**" : "vrprop/" + rig + "/**";
            return "vrprop/" + (anyRig ? "*" : rig) + "/prop/" + prop + "/state";
        }
    }
}
