// TEST-ONLY STAND-IN FOR UNITY'S UnityEngine ASSEMBLY. NEVER SHIPPED, NEVER COPIED INTO THE PACKAGE.
// It declares exactly the UnityEngine API that the package's Runtime, Editor and sample code calls,
// with Unity's names and signatures, so that `make test` compiles that code and a misspelt Unity call
// fails CI. Where the package's tests drive components, members behave as Unity documents them
// (transform hierarchy, quaternion algebra, component lookup); everything else does the least that
// compiles. Add a member here only when package code starts using it, checked against Unity's manual.
using System;
using System.Collections.Generic;
using System.Runtime.CompilerServices;

[assembly: InternalsVisibleTo("VRProp.Unity.Tests")]

namespace UnityEngine
{
    public class Object
    {
        public string name { get; set; }
        public static void DestroyImmediate(Object obj) { }
    }

    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public override string ToString() { return "(" + x + ", " + y + ", " + z + ")"; }
    }

    public struct Quaternion
    {
        public float x, y, z, w;
        public Quaternion(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
        public static Quaternion identity { get { return new Quaternion(0, 0, 0, 1); } }

        public static Quaternion operator *(Quaternion a, Quaternion b)
        {
            return new Quaternion(a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                                  a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
        }

        public static Vector3 operator *(Quaternion q, Vector3 v)
        {
            Quaternion r = q * new Quaternion(v.x, v.y, v.z, 0) * new Quaternion(-q.x, -q.y, -q.z, q.w);
            return new Vector3(r.x, r.y, r.z);
        }
    }

    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a) { this.r = r; this.g = g; this.b = b; this.a = a; }
    }

    public struct Rect
    {
        public float x, y, width, height;
        public Rect(float x, float y, float width, float height) { this.x = x; this.y = y; this.width = width; this.height = height; }
    }

    public class Component : Object
    {
        internal GameObject owner;
        public GameObject gameObject { get { return owner; } }
        public Transform transform { get { return owner.transform; } }
        public T GetComponent<T>() where T : class { return owner.GetComponent<T>(); }
        public T GetComponentInChildren<T>() where T : class { return owner.GetComponentInChildren<T>(); }
        public T[] GetComponentsInChildren<T>(bool includeInactive) where T : class { return owner.GetComponentsInChildren<T>(); }
    }

    public class Behaviour : Component
    {
        public bool enabled { get; set; } = true;
    }

    public class MonoBehaviour : Behaviour { }

    public class Transform : Component
    {
        private Transform parentTransform;
        public Vector3 localPosition { get; set; }
        public Quaternion localRotation { get; set; } = Quaternion.identity;
        public Transform parent { get { return parentTransform; } }
        public void SetParent(Transform p) { parentTransform = p; }

        public Vector3 position
        {
            get { return parentTransform == null ? localPosition : parentTransform.TransformPoint(localPosition); }
            set { localPosition = parentTransform == null ? value : parentTransform.InverseTransformPoint(value); }
        }

        public Quaternion rotation
        {
            get { return parentTransform == null ? localRotation : parentTransform.rotation * localRotation; }
            set { localRotation = parentTransform == null ? value : Inverse(parentTransform.rotation) * value; }
        }

        public Vector3 TransformPoint(Vector3 p) { return position + rotation * p; }

        public Vector3 InverseTransformPoint(Vector3 p)
        {
            Vector3 o = position;
            return Inverse(rotation) * new Vector3(p.x - o.x, p.y - o.y, p.z - o.z);
        }

        private static Quaternion Inverse(Quaternion q) { return new Quaternion(-q.x, -q.y, -q.z, q.w); }
    }

    public class GameObject : Object
    {
        private readonly List<Component> components = new List<Component>();
        private readonly List<GameObject> children = new List<GameObject>();

        public GameObject(string name)
        {
            this.name = name;
            var t = new Transform();
            t.owner = this;
            components.Add(t);
        }

        public Transform transform { get { return (Transform)components[0]; } }

        public T AddComponent<T>() where T : Component, new()
        {
            var c = new T();
            c.owner = this;
            components.Add(c);
            return c;
        }

        /// <summary>Stub only (Unity sets the parent through Transform.SetParent): keeps the hierarchy for component lookups.</summary>
        internal void AdoptChild(GameObject child) { children.Add(child); child.transform.SetParent(transform); }

        public T GetComponent<T>() where T : class
        {
            foreach (Component c in components) if (c is T) return c as T;
            return null;
        }

        public T GetComponentInChildren<T>() where T : class
        {
            T[] all = GetComponentsInChildren<T>();
            return all.Length > 0 ? all[0] : null;
        }

        internal T[] GetComponentsInChildren<T>() where T : class
        {
            var found = new List<T>();
            foreach (Component c in components) if (c is T) found.Add(c as T);
            foreach (GameObject g in children) found.AddRange(g.GetComponentsInChildren<T>());
            return found.ToArray();
        }
    }

    public class Mesh : Object
    {
        internal readonly List<string> blendShapeNames = new List<string>();
        public int blendShapeCount { get { return blendShapeNames.Count; } }
        public int GetBlendShapeIndex(string blendShapeName) { return blendShapeNames.IndexOf(blendShapeName); }
    }

    public class Material : Object
    {
        internal readonly Dictionary<string, Color> colors = new Dictionary<string, Color>();
        public bool HasProperty(string propertyName) { return colors.ContainsKey(propertyName); }
        public Color GetColor(string propertyName) { return colors[propertyName]; }
    }

    public sealed class MaterialPropertyBlock
    {
        internal readonly Dictionary<string, Color> colors = new Dictionary<string, Color>();
        public void SetColor(string propertyName, Color value) { colors[propertyName] = value; }
    }

    public class Renderer : Component
    {
        internal MaterialPropertyBlock stored = new MaterialPropertyBlock();
        public bool enabled { get; set; } = true;
        public Material sharedMaterial { get; set; }
        public void GetPropertyBlock(MaterialPropertyBlock properties)
        {
            properties.colors.Clear();
            foreach (KeyValuePair<string, Color> c in stored.colors) properties.colors[c.Key] = c.Value;
        }
        public void SetPropertyBlock(MaterialPropertyBlock properties)
        {
            stored = new MaterialPropertyBlock();
            foreach (KeyValuePair<string, Color> c in properties.colors) stored.colors[c.Key] = c.Value;
        }
    }

    public class SkinnedMeshRenderer : Renderer
    {
        internal readonly Dictionary<int, float> weights = new Dictionary<int, float>();
        public Mesh sharedMesh { get; set; }
        public void SetBlendShapeWeight(int index, float value) { weights[index] = value; }
        public float GetBlendShapeWeight(int index) { float w; return weights.TryGetValue(index, out w) ? w : 0; }
    }

    public static class Debug
    {
        internal static readonly List<string> logged = new List<string>();
        public static void Log(object message) { logged.Add("log: " + message); }
        public static void LogWarning(object message) { logged.Add("warning: " + message); }
        public static void LogWarning(object message, Object context) { logged.Add("warning: " + message); }
        public static void LogError(object message, Object context) { logged.Add("error: " + message); }
    }

    public static class Time
    {
        public static float deltaTime { get; internal set; } = 1f / 60;
    }

    public static class Application
    {
        public static string streamingAssetsPath { get; internal set; } = "/stub/Assets/StreamingAssets";
        public static string dataPath { get; internal set; } = "/stub/Assets";
    }

    public static class GUI
    {
        public static void Label(Rect position, string text) { }
    }

    [AttributeUsage(AttributeTargets.Class)]
    public sealed class AddComponentMenu : Attribute { public AddComponentMenu(string menuName) { } }

    [AttributeUsage(AttributeTargets.Class)]
    public sealed class DefaultExecutionOrder : Attribute { public DefaultExecutionOrder(int order) { } }

    [AttributeUsage(AttributeTargets.Class)]
    public sealed class DisallowMultipleComponent : Attribute { }

    [AttributeUsage(AttributeTargets.Field)]
    public class PropertyAttribute : Attribute { }

    public sealed class TooltipAttribute : PropertyAttribute { public TooltipAttribute(string tooltip) { } }

    public sealed class MinAttribute : PropertyAttribute { public MinAttribute(float min) { } }
}

namespace UnityEngine.SceneManagement
{
    public struct Scene { public string path; }

    public class SceneManager
    {
        internal static Scene active;
        public static Scene GetActiveScene() { return active; }
    }
}
