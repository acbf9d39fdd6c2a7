using System;
using System.Collections.Generic;
using System.IO;
using System.Text;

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
            if (!System.IO.File.Exists(file))
                throw new PropBundleException(file, "missing (a prop bundle is a folder with prop.json and mesh.glb)");
            Dictionary<string, object> root;
            try
            {
                root = MiniJson.Parse(System.IO.File.ReadAllText(file, Encoding.UTF8)) as Dictionary<string, object>;
            }
            catch (FormatException e)
            {
                throw new PropBundleException(file, "not valid JSON: " + e.Message, e);
            }
            if (root == null) throw new PropBundleException(file, "must hold a JSON object");
            var fields = new Fields(file, root);
            return new PropBundle(folder, fields);
        }

        private PropBundle(string folder, Fields f)
        {
            Folder = Path.GetFullPath(folder);
            if (f.String("format") != Format) f.Fail("format", "must be '" + Format + "'");
            if (f.Integer("format_version") > FormatVersion)
                f.Fail("format_version", "is newer than this reader (" + FormatVersion + ")");
            Name = f.String("name");
            if (!IsPropId(Name)) f.Fail("name", "1-" + MaxNameLength + " characters from [A-Za-z0-9_-] (it becomes the protocol's prop id)");
            BlendShapes = f.Names("blend_shapes");
            Sections = SectionNames(f);
            MeshPath = Path.Combine(Folder, f.String("mesh"));
            if (!System.IO.File.Exists(MeshPath)) f.Fail("mesh", "names " + MeshPath + ", which is missing");
            string model = f.OptionalString("model");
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

        private static string[] SectionNames(Fields f)
        {
            List<object> sections = f.List("sections");
            if (sections.Count == 0) f.Fail("sections", "at least one section");
            var names = new string[sections.Count];
            for (int i = 0; i < sections.Count; i++)
            {
                var s = sections[i] as Dictionary<string, object>;
                object name;
                if (s == null || !s.TryGetValue("name", out name) || !(name is string))
                    f.Fail("sections[" + i + "].name", "must be a string");
                names[i] = (string)s["name"];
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

        /// <summary>Typed reads of prop.json's fields, each fault named as "file: field ...".</summary>
        private sealed class Fields
        {
            private readonly string file;
            private readonly Dictionary<string, object> root;

            public Fields(string file, Dictionary<string, object> root) { this.file = file; this.root = root; }

            public void Fail(string field, string why) { throw new PropBundleException(file, field + " " + why); }

            private object Required(string field)
            {
                object v;
                if (!root.TryGetValue(field, out v)) Fail(field, "is missing");
                return v;
            }

            public string String(string field)
            {
                var s = Required(field) as string;
                if (s == null) Fail(field, "must be a string");
                return s;
            }

            public string OptionalString(string field)
            {
                object v;
                if (!root.TryGetValue(field, out v) || v == null) return null;
                if (!(v is string)) Fail(field, "must be a string or null");
                return (string)v;
            }

            public long Integer(string field)
            {
                var n = Required(field) as MiniJson.JsonNumber;
                long value;
                if (n == null || !long.TryParse(n.Text, out value)) Fail(field, "must be an integer");
                return long.Parse(n.Text);
            }

            public List<object> List(string field)
            {
                var l = Required(field) as List<object>;
                if (l == null) Fail(field, "must be an array");
                return l;
            }

            public string[] Names(string field)
            {
                List<object> list = List(field);
                var names = new string[list.Count];
                var seen = new HashSet<string>();
                for (int i = 0; i < list.Count; i++)
                {
                    var s = list[i] as string;
                    if (string.IsNullOrEmpty(s) || !seen.Add(s)) Fail(field, "must be distinct non-empty names");
                    names[i] = s;
                }
                return names;
            }
        }
    }
}
