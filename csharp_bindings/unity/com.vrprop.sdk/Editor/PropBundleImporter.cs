using System;
using System.Collections.Generic;
using System.IO;
using UnityEditor;
using UnityEngine;
using VRProp.Bundles;

namespace VRProp.Unity.Editor
{
    /// <summary>
    /// Turns a prop bundle folder into a prefab: validates the bundle (prop.json, mesh.glb), copies
    /// it to StreamingAssets/VRProp/&lt;name&gt; (what the in-process tracker reads at run time), imports
    /// its mesh with glTFast (morph targets become blend shapes) and saves Assets/VRProp/Props/&lt;name&gt;.prefab
    /// with a VRPropBinding whose prop id and blend-shape names come from prop.json.
    /// </summary>
    public static class PropBundleImporter
    {
        private const string PropsFolder = "Assets/VRProp/Props";
        private const string Title = "VRProp";

        [MenuItem("Assets/VRProp/Import Prop Bundle...")]
        private static void ImportFromMenu()
        {
            string folder = EditorUtility.OpenFolderPanel("Choose a VRProp prop bundle folder (prop.json, mesh.glb)", "", "");
            if (string.IsNullOrEmpty(folder)) return;
            string prefab;
            List<string> warnings;
            string error = TryImport(folder, out prefab, out warnings);
            if (error != null)
            {
                EditorUtility.DisplayDialog(Title, error, "OK");
                return;
            }
            foreach (string w in warnings) Debug.LogWarning("VRProp: " + w);
            Selection.activeObject = AssetDatabase.LoadAssetAtPath<GameObject>(prefab);
            EditorUtility.DisplayDialog(Title, "Imported " + Path.GetFileName(folder) + " as " + prefab +
                                        (warnings.Count > 0 ? "\n\n" + string.Join("\n", warnings.ToArray()) : ""), "OK");
        }

        /// <summary>Imports a bundle; returns null and the prefab path, or an error naming the file and field.</summary>
        public static string TryImport(string bundleFolder, out string prefabPath, out List<string> warnings)
        {
            prefabPath = null;
            warnings = new List<string>();
            PropBundle bundle;
            try
            {
                bundle = PropBundle.Load(bundleFolder);
                bundle.LoadMesh();  // its morph targets must be the bundle's blend shapes
            }
            catch (PropBundleException e)
            {
                return "This is not a usable prop bundle:\n" + e.Message;
            }
            string streaming = Path.Combine(Application.streamingAssetsPath, "VRProp", bundle.Name);
            CopyFolder(bundle.Folder, streaming);
            string assetFolder = PropsFolder + "/" + bundle.Name;
            CopyFolder(bundle.Folder, Path.Combine(Path.GetDirectoryName(Application.dataPath), assetFolder), "mesh.glb");
            string meshAsset = assetFolder + "/" + Path.GetFileName(bundle.MeshPath);
            AssetDatabase.Refresh();
            AssetDatabase.ImportAsset(meshAsset);
            var model = AssetDatabase.LoadAssetAtPath<GameObject>(meshAsset);
            if (model == null)
                return meshAsset + " was not imported as a model: is glTFast (com.unity.cloud.gltfast) installed?";
            var instance = (GameObject)PrefabUtility.InstantiatePrefab(model);
            try
            {
                instance.name = bundle.Name;
                var binding = instance.AddComponent<VRPropBinding>();
                binding.propId = bundle.Name;
                binding.blendShapes = bundle.BlendShapes;
                binding.skinnedMesh = instance.GetComponentInChildren<SkinnedMeshRenderer>();
                warnings.AddRange(MissingBlendShapes(bundle, binding.skinnedMesh));
                prefabPath = PropsFolder + "/" + bundle.Name + ".prefab";
                PrefabUtility.SaveAsPrefabAsset(instance, prefabPath);
            }
            finally
            {
                UnityEngine.Object.DestroyImmediate(instance);
            }
            return null;
        }

        /// <summary>The bundle's blend shapes the imported mesh lacks, each as a message.</summary>
        public static List<string> MissingBlendShapes(PropBundle bundle, SkinnedMeshRenderer renderer)
        {
            var missing = new List<string>();
            if (bundle.BlendShapes.Length == 0) return missing;
            if (renderer == null || renderer.sharedMesh == null)
            {
                missing.Add(bundle.Name + ": the imported mesh has no SkinnedMeshRenderer, so its blend shapes cannot move");
                return missing;
            }
            foreach (string name in bundle.BlendShapes)
                if (renderer.sharedMesh.GetBlendShapeIndex(name) < 0)
                    missing.Add(bundle.Name + ": the imported mesh has no blend shape '" + name + "' (" + renderer.sharedMesh.blendShapeCount + " shapes)");
            return missing;
        }

        private static void CopyFolder(string from, string to, string only = null)
        {
            Directory.CreateDirectory(to);
            foreach (string file in Directory.GetFiles(from))
            {
                string name = Path.GetFileName(file);
                if (only != null && name != only) continue;
                File.Copy(file, Path.Combine(to, name), true);
            }
        }
    }
}
