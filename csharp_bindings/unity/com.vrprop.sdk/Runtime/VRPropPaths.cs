using System.IO;
using UnityEngine;

namespace VRProp.Unity
{
    /// <summary>Paths in components: absolute, or relative to StreamingAssets (where builds keep bundles and sequences).</summary>
    public static class VRPropPaths
    {
        public static string Resolve(string path)
        {
            if (string.IsNullOrEmpty(path) || Path.IsPathRooted(path)) return path;
            return Path.Combine(Application.streamingAssetsPath, path);
        }
    }
}
