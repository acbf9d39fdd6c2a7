using System;
using System.IO;

namespace VRProp.Tests
{
    /// <summary>Locates the repository from the test assembly (build/csharp/ two levels below the root).</summary>
    internal static class TestPaths
    {
        internal static string Repo(string relative)
        {
            string root = Environment.GetEnvironmentVariable("VRP_REPO_ROOT");
            if (string.IsNullOrEmpty(root))
            {
                string dir = Path.GetDirectoryName(typeof(TestPaths).Assembly.Location);
                root = Path.GetFullPath(Path.Combine(dir, "..", ".."));
            }
            return Path.Combine(root, relative);
        }
    }
}
