using System;
using System.IO;
using System.Net;
using System.Net.Sockets;

namespace VRProp.Tests
{
    /// <summary>What both test assemblies (VRProp.Tests, VRProp.Unity.Tests) need of their surroundings.</summary>
    internal static class TestEnvironment
    {
        /// <summary>A path in the repository: VRP_REPO_ROOT, else the first folder above the test assembly holding VERSION.</summary>
        internal static string Repo(string relative)
        {
            string root = Environment.GetEnvironmentVariable("VRP_REPO_ROOT");
            if (string.IsNullOrEmpty(root)) root = RootAbove(Path.GetDirectoryName(typeof(TestEnvironment).Assembly.Location));
            return Path.Combine(root, relative);
        }

        private static string RootAbove(string dir)
        {
            for (string d = Path.GetFullPath(dir); d != null; d = Path.GetDirectoryName(d))
                if (File.Exists(Path.Combine(d, "VERSION")) && Directory.Exists(Path.Combine(d, "native_plugin"))) return d;
            throw new InvalidOperationException("no repository above " + dir + ": set VRP_REPO_ROOT");
        }

        /// <summary>A TCP port on loopback that was free a moment ago.</summary>
        internal static ushort FreePort()
        {
            var l = new TcpListener(IPAddress.Loopback, 0);
            l.Start();
            int port = ((IPEndPoint)l.LocalEndpoint).Port;
            l.Stop();
            return (ushort)port;
        }
    }
}
