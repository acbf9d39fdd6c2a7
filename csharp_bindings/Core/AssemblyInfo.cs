using System.Runtime.CompilerServices;

// The tests read JSON (golden vectors, bundles) with the library's own reader.
[assembly: InternalsVisibleTo("VRProp.Tests")]
