using System.Collections.Generic;
using System.IO;
using UnityEditor;
using UnityEditor.SceneManagement;
using UnityEngine;
using VRProp.Unity;

namespace VRProp.Samples.Editor
{
    /// <summary>
    /// Builds the props demo scene from the prefabs the bundle importer made (Assets/VRProp/Props):
    /// a board anchor at the origin, a source, one binding per prop, and the status overlay.
    /// </summary>
    public static class CreatePropsDemoScene
    {
        private const string PropsFolder = "Assets/VRProp/Props";
        private const string ScenePath = "Assets/VRProp/PropsDemo.unity";

        [MenuItem("VRProp/Create Props Demo Scene (network)")]
        private static void CreateNetwork() { Create(inProcess: false); }

        [MenuItem("VRProp/Create Props Demo Scene (in-process, recorded sequence)")]
        private static void CreateInProcess() { Create(inProcess: true); }

        public static void Create(bool inProcess)
        {
            List<GameObject> prefabs = PropPrefabs();
            if (prefabs.Count == 0)
            {
                EditorUtility.DisplayDialog("VRProp", "No prop prefabs in " + PropsFolder + ": import bundles first (Assets > VRProp > Import Prop Bundle...).", "OK");
                return;
            }
            EditorSceneManager.NewScene(NewSceneSetup.DefaultGameObjects, NewSceneMode.Single);
            var board = new GameObject("Board (world anchor)");
            var sources = new GameObject("VRProp");
            VRPropSource source;
            if (inProcess)
            {
                var sequence = sources.AddComponent<VRPropSequenceSource>();
                var tracker = sources.AddComponent<VRPropTracker>();
                tracker.frameSource = sequence;
                source = tracker;
            }
            else source = sources.AddComponent<VRPropSubscriber>();
            var bindings = new List<VRPropBinding>();
            foreach (GameObject prefab in prefabs)
            {
                var instance = (GameObject)PrefabUtility.InstantiatePrefab(prefab);
                var binding = instance.GetComponent<VRPropBinding>();
                if (binding == null) continue;
                binding.source = source;
                binding.worldAnchor = board.transform;
                bindings.Add(binding);
            }
            var status = sources.AddComponent<PropsDemoStatus>();
            status.source = source;
            status.bindings = bindings.ToArray();
            EditorSceneManager.SaveScene(EditorSceneManager.GetActiveScene(), ScenePath);
        }

        private static List<GameObject> PropPrefabs()
        {
            var prefabs = new List<GameObject>();
            if (!Directory.Exists(PropsFolder)) return prefabs;
            foreach (string file in Directory.GetFiles(PropsFolder, "*.prefab"))
            {
                var prefab = AssetDatabase.LoadAssetAtPath<GameObject>(file.Replace('\\', '/'));
                if (prefab != null) prefabs.Add(prefab);
            }
            return prefabs;
        }
    }
}
