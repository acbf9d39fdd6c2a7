using System;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Text;

namespace VRProp.Bundles
{
    /// <summary>
    /// Typed reads of a parsed JSON file (prop.json, sequence.json, a glb's JSON chunk), each fault
    /// an exception of the caller's kind saying "file: field why". Field names are written as the
    /// JSON path a person would look for ("intrinsics.fx", "meshes[0].primitives").
    /// </summary>
    internal sealed class JsonFields
    {
        private readonly string file;
        private readonly Func<string, string, Exception> error;

        /// <param name="file">named in every message</param>
        /// <param name="error">makes the exception from (file, message)</param>
        public JsonFields(string file, Func<string, string, Exception> error)
        {
            this.file = file;
            this.error = error;
        }

        /// <summary>Reads and parses a JSON file whose top level is an object.</summary>
        public static Dictionary<string, object> ReadObject(string file, Func<string, string, Exception> error, string missingHint)
        {
            if (!File.Exists(file)) throw error(file, "missing (" + missingHint + ")");
            object root;
            try { root = MiniJson.Parse(File.ReadAllText(file, Encoding.UTF8)); }
            catch (FormatException e) { throw error(file, "not valid JSON: " + e.Message); }
            var obj = root as Dictionary<string, object>;
            if (obj == null) throw error(file, "must hold a JSON object");
            return obj;
        }

        public Exception Fail(string field, string why) { throw error(file, field + " " + why); }

        private static string Path(string where, string field) { return string.IsNullOrEmpty(where) ? field : where + "." + field; }

        public object Field(Dictionary<string, object> o, string field, string where = "")
        {
            object v;
            if (!o.TryGetValue(field, out v)) Fail(Path(where, field), "is missing");
            return v;
        }

        public bool Has(Dictionary<string, object> o, string field) { object v; return o.TryGetValue(field, out v) && v != null; }

        public string Str(Dictionary<string, object> o, string field, string where = "")
        {
            var s = Field(o, field, where) as string;
            if (s == null) Fail(Path(where, field), "must be a string");
            return s;
        }

        /// <summary>A string, or null when the field is absent or null.</summary>
        public string OptionalStr(Dictionary<string, object> o, string field, string where = "")
        {
            if (!Has(o, field)) return null;
            return Str(o, field, where);
        }

        public double Num(Dictionary<string, object> o, string field, string where = "")
        {
            var n = Field(o, field, where) as MiniJson.JsonNumber;
            if (n == null) Fail(Path(where, field), "must be a number");
            return n.AsDouble;
        }

        public int Int(Dictionary<string, object> o, string field, string where = "") { return AsInt(Field(o, field, where), Path(where, field)); }

        /// <summary>An integer field, or `otherwise` when absent.</summary>
        public int OptionalInt(Dictionary<string, object> o, string field, int otherwise, string where = "")
        {
            return Has(o, field) ? Int(o, field, where) : otherwise;
        }

        public int AsInt(object value, string what)
        {
            var n = value as MiniJson.JsonNumber;
            int v = 0;
            if (n == null || !int.TryParse(n.Text, NumberStyles.AllowLeadingSign, CultureInfo.InvariantCulture, out v)) Fail(what, "must be an integer");
            return v;
        }

        public ulong U64(Dictionary<string, object> o, string field, string where = "")
        {
            var n = Field(o, field, where) as MiniJson.JsonNumber;
            ulong v = 0;
            if (n == null || !ulong.TryParse(n.Text, NumberStyles.None, CultureInfo.InvariantCulture, out v))
                Fail(Path(where, field), "must be a non-negative integer");
            return v;
        }

        public Dictionary<string, object> Obj(Dictionary<string, object> o, string field, string where = "")
        {
            return AsObj(Field(o, field, where), Path(where, field));
        }

        public Dictionary<string, object> AsObj(object value, string what)
        {
            var d = value as Dictionary<string, object>;
            if (d == null) Fail(what, "must be an object");
            return d;
        }

        public List<object> List(Dictionary<string, object> o, string field, string where = "")
        {
            var l = Field(o, field, where) as List<object>;
            if (l == null) Fail(Path(where, field), "must be an array");
            return l;
        }

        /// <summary>An array field, or an empty list when absent or null.</summary>
        public List<object> OptionalList(Dictionary<string, object> o, string field, string where = "")
        {
            return Has(o, field) ? List(o, field, where) : new List<object>();
        }

        /// <summary>list[index] as an object; a missing index is named.</summary>
        public Dictionary<string, object> At(List<object> list, int index, string what)
        {
            if (index < 0 || index >= list.Count) Fail(what + "[" + index + "]", "does not exist");
            return AsObj(list[index], what + "[" + index + "]");
        }
    }
}
