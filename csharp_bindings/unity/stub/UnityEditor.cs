// TEST-ONLY STAND-IN FOR UNITY'S UnityEditor ASSEMBLY. NEVER SHIPPED, NEVER COPIED INTO THE PACKAGE.
// Exactly the UnityEditor API the package's Editor and sample code calls, with Unity's names and
// signatures, so `make test` compiles that code. Members do the least that compiles.
using System;
using UnityEngine;
using UnityEngine.SceneManagement;

namespace UnityEditor
{
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MenuItem : Attribute { public MenuItem(string itemName) { } }

    public static class EditorUtility
    {
        public static string OpenFolderPanel(string title, string folder, string defaultName) { return ""; }
        public static bool DisplayDialog(string title, string message, string ok) { return true; }
    }

    public static class AssetDatabase
    {
        public static void Refresh() { }
        public static void ImportAsset(string path) { }
        public static T LoadAssetAtPath<T>(string assetPath) where T : UnityEngine.Object { return null; }
    }

    public static class PrefabUtility
    {
        public static UnityEngine.Object InstantiatePrefab(UnityEngine.Object assetComponentOrGameObject) { return new GameObject(assetComponentOrGameObject.name); }
        public static GameObject SaveAsPrefabAsset(GameObject instanceRoot, string assetPath) { return instanceRoot; }
    }

    public static class Selection
    {
        public static UnityEngine.Object activeObject { get; set; }
    }
}

namespace UnityEditor.SceneManagement
{
    public enum NewSceneSetup { EmptyScene, DefaultGameObjects }
    public enum NewSceneMode { Single, Additive }

    public sealed class EditorSceneManager : SceneManager
    {
        public static Scene NewScene(NewSceneSetup setup, NewSceneMode mode) { return new Scene(); }
        public static bool SaveScene(Scene scene, string dstScenePath) { return true; }
    }
}
