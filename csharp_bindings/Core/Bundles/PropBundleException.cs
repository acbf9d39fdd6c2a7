using System;

namespace VRProp.Bundles
{
    /// <summary>A prop bundle that cannot be used: names the file and, where one is at fault, the field.</summary>
    public sealed class PropBundleException : Exception
    {
        /// <summary>The file at fault (prop.json or the mesh).</summary>
        public string File { get; private set; }

        public PropBundleException(string file, string message, Exception inner = null)
            : base(file + ": " + message, inner)
        {
            File = file;
        }
    }
}
