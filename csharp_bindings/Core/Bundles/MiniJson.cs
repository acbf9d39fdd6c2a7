using System;
using System.Collections.Generic;
using System.Globalization;
using System.Text;

namespace VRProp.Bundles
{
    /// <summary>
    /// A small JSON reader for prop.json and the tests' golden files (Mono 6.8 and Unity have no
    /// System.Text.Json). Numbers stay as their source text so 64-bit integers and doubles compare
    /// exactly. Objects: Dictionary&lt;string, object&gt;; arrays: List&lt;object&gt;; numbers:
    /// JsonNumber. Malformed text is a FormatException naming the offset.
    /// </summary>
    internal static class MiniJson
    {
        internal sealed class JsonNumber
        {
            public readonly string Text;
            public JsonNumber(string text) { Text = text; }
            public double AsDouble { get { return double.Parse(Text, NumberStyles.Float, CultureInfo.InvariantCulture); } }
            public ulong AsUInt64 { get { return ulong.Parse(Text, NumberStyles.None, CultureInfo.InvariantCulture); } }
        }

        internal static object Parse(string text)
        {
            if (text == null) throw new ArgumentNullException("text");
            int i = 0;
            object v = Value(text, ref i);
            Skip(text, ref i);
            if (i != text.Length) throw new FormatException("trailing characters at offset " + i);
            return v;
        }

        private static void Skip(string s, ref int i) { while (i < s.Length && char.IsWhiteSpace(s[i])) i++; }

        private static char Peek(string s, int i)
        {
            if (i >= s.Length) throw new FormatException("unexpected end of text at offset " + i);
            return s[i];
        }

        private static object Value(string s, ref int i)
        {
            Skip(s, ref i);
            char c = Peek(s, i);
            if (c == '{') return Object(s, ref i);
            if (c == '[') return Array(s, ref i);
            if (c == '"') return Str(s, ref i);
            if (Literal(s, ref i, "true")) return true;
            if (Literal(s, ref i, "false")) return false;
            if (Literal(s, ref i, "null")) return null;
            int start = i;
            while (i < s.Length && "+-0123456789.eE".IndexOf(s[i]) >= 0) i++;
            if (i == start) throw new FormatException("unexpected '" + c + "' at offset " + i);
            string number = s.Substring(start, i - start);
            double ignored;
            if (!double.TryParse(number, NumberStyles.Float, CultureInfo.InvariantCulture, out ignored))
                throw new FormatException("'" + number + "' at offset " + start + " is not a number");
            return new JsonNumber(number);
        }

        private static Dictionary<string, object> Object(string s, ref int i)
        {
            var obj = new Dictionary<string, object>();
            i++;
            Skip(s, ref i);
            if (Peek(s, i) == '}') { i++; return obj; }
            while (true)
            {
                Skip(s, ref i);
                string key = Str(s, ref i);
                Skip(s, ref i);
                Expect(s, ref i, ':');
                obj[key] = Value(s, ref i);
                Skip(s, ref i);
                if (Peek(s, i) == ',') { i++; continue; }
                Expect(s, ref i, '}');
                return obj;
            }
        }

        private static List<object> Array(string s, ref int i)
        {
            var list = new List<object>();
            i++;
            Skip(s, ref i);
            if (Peek(s, i) == ']') { i++; return list; }
            while (true)
            {
                list.Add(Value(s, ref i));
                Skip(s, ref i);
                if (Peek(s, i) == ',') { i++; continue; }
                Expect(s, ref i, ']');
                return list;
            }
        }

        private static bool Literal(string s, ref int i, string word)
        {
            if (string.CompareOrdinal(s, i, word, 0, word.Length) != 0) return false;
            i += word.Length;
            return true;
        }

        private static void Expect(string s, ref int i, char c)
        {
            if (Peek(s, i) != c) throw new FormatException("expected '" + c + "' at offset " + i);
            i++;
        }

        private static string Str(string s, ref int i)
        {
            Expect(s, ref i, '"');
            var sb = new StringBuilder();
            while (Peek(s, i) != '"')
            {
                if (s[i] == '\\')
                {
                    i++;
                    char e = Peek(s, i);
                    if (e == 'u')
                    {
                        if (i + 4 >= s.Length) throw new FormatException("short \\u escape at offset " + i);
                        sb.Append((char)Convert.ToInt32(s.Substring(i + 1, 4), 16));
                        i += 4;
                    }
                    else sb.Append(e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e == 'b' ? '\b' : e == 'f' ? '\f' : e);
                }
                else sb.Append(s[i]);
                i++;
            }
            i++;
            return sb.ToString();
        }
    }
}
