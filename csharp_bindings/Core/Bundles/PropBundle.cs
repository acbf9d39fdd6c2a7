using System;
using System.Collections.Generic;
using System.IO;

namespace VRProp.Bundles
{
    /// <summary>
    /// A prop bundle folder as an engine needs it: prop.json's name (the protocol's prop id), the
    /// blend-shape names in the order of a PropState's weights, the section names and files.
    /// The tracker reads the rest (segmentation, network) natively. Mirrors the reference loader
    /// (python/vrprop/props/bundle.py) in the fields it reads and in how it names a fault.
    /// </summary>
    public sealed class PropBundle
    {
        /// <summary>The prop.json "format" this reader accepts.</summary>
        public const string Format = "vrprop-prop";
        /// <summary>The newest prop.json "format_version" this reader understands.</summary>
        public const int FormatVersion = 1;
        private const int MaxNameLength = 64;  // the protocol's prop id field

        public string Folder { get; private set; }
        public string Name { get; private set; }
        /// <summary>Blend-shape names: weight i of a PropState drives BlendShapes[i].</summary>
        public string[] BlendShapes { get; private set; }
        public string[] Sections { get; private set; }
        /// <summary>The mesh (glb with morph targets), a full path.</summary>
        public string MeshPath { get; private set; }
        /// <summary>The trained model, a full path; null for a bundle not yet trained.</summary>
        public string ModelPath { get; private set; }

        /// <summary>Reads and checks a bundle folder (or its prop.json); PropBundleException naming the file and field.</summary>
        public static PropBundle Load(string path)
        {
            if (string.IsNullOrEmpty(path)) throw new ArgumentException("a bundle folder is needed", "path");
            string folder = Path.GetFileName(path) == "prop.json" ? Path.GetDirectoryName(path) : path;
            string file = Path.Combine(folder, "prop.json");
            Func<string, string, Exception> error = (at, why) => new PropBundleException(at, why);
            Dictionary<string, object> root = JsonFields.ReadObject(file, error, "a prop bundle is a folder with prop.json and mesh.glb");
            return new PropBundle(folder, new JsonFields(file, error), root);
        }

        private PropBundle(string folder, JsonFields f, Dictionary<string, object> root)
        {
            Folder = Path.GetFullPath(folder);
            if (f.Str(root, "format") != Format) f.Fail("format", "must be '" + Format + "'");
            if (f.Int(root, "format_version") > FormatVersion)
                f.Fail("format_version", "is newer than this reader (" + FormatVersion + ")");
            Name = f.Str(root, "name");
            if (!IsPropId(Name)) f.Fail("name", "1-" + MaxNameLength + " characters from [A-Za-z0-9_-] (it becomes the protocol's prop id)");
            BlendShapes = Names(f, f.List(root, "blend_shapes"), "blend_shapes");
            Sections = SectionNames(f, f.List(root, "sections"));
            MeshPath = Path.Combine(Folder, f.Str(root, "mesh"));
            if (!System.IO.File.Exists(MeshPath)) f.Fail("mesh", "names " + MeshPath + ", which is missing");
            string model = f.OptionalStr(root, "model");
            ModelPath = model == null ? null : Path.Combine(Folder, model);
            if (ModelPath != null && !System.IO.File.Exists(ModelPath)) f.Fail("model", "names " + ModelPath + ", which is missing");
        }

        /// <summary>Reads the bundle's mesh and checks its morph targets are the bundle's blend shapes.</summary>
        public BlendShapeMesh LoadMesh()
        {
            BlendShapeMesh mesh = BlendShapeMesh.ReadGlb(MeshPath);
            if (!SameNames(mesh.TargetNames, BlendShapes))
                throw new PropBundleException(MeshPath, "morph targets [" + string.Join(", ", mesh.TargetNames) +
                                              "] do not match prop.json: blend_shapes [" + string.Join(", ", BlendShapes) + "]");
            if (!SameNames(mesh.SectionNames, Sections))
                throw new PropBundleException(MeshPath, "materials [" + string.Join(", ", mesh.SectionNames) +
                                              "] do not match prop.json: sections [" + string.Join(", ", Sections) + "]");
            return mesh;
        }

        private static string[] SectionNames(JsonFields f, List<object> sections)
        {
            if (sections.Count == 0) f.Fail("sections", "at least one section");
            var names = new string[sections.Count];
            for (int i = 0; i < sections.Count; i++) names[i] = f.Str(f.AsObj(sections[i], "sections[" + i + "]"), "name", "sections[" + i + "]");
            return names;
        }

        private static string[] Names(JsonFields f, List<object> list, string field)
        {
            var names = new string[list.Count];
            var seen = new HashSet<string>();
            for (int i = 0; i < list.Count; i++)
            {
                names[i] = list[i] as string;
                if (string.IsNullOrEmpty(names[i]) || !seen.Add(names[i])) f.Fail(field, "must be distinct non-empty names");
            }
            return names;
        }

        private static bool IsPropId(string name)
        {
            if (name.Length < 1 || name.Length > MaxNameLength) return false;
            foreach (char c in name)
                if (!(c >= 'a' && c <= 'z' || c >= 'A' && c <= 'Z' || c >= '0' && c <= '9' || c == '_' || c == '-')) return false;
            return true;
        }

        private static bool SameNames(string[] a, string[] b)
        {
            if (a.Length != b.Length) return false;
            for (int i = 0; i < a.Length; i++) if (a[i] != b[i]) return false;
            return true;
        }
    }
}
