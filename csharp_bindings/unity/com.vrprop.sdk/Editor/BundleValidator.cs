using UnityEditor;
using UnityEngine;
using VRProp.Bundles;

namespace VRProp.Unity.Editor
{
    /// <summary>Checks a bundle folder without importing it, with the message the tracker would give.</summary>
    public static class BundleValidator
    {
        [MenuItem("Assets/VRProp/Validate Prop Bundle...")]
        private static void ValidateFromMenu()
        {
            string folder = EditorUtility.OpenFolderPanel("Choose a VRProp prop bundle folder", "", "");
            if (string.IsNullOrEmpty(folder)) return;
            string result = Validate(folder);
            EditorUtility.DisplayDialog("VRProp", result ?? Describe(folder), "OK");
        }

        /// <summary>Null when the bundle is usable, else the fault (file and field).</summary>
        public static string Validate(string folder)
        {
            try
            {
                PropBundle.Load(folder).LoadMesh();
                return null;
            }
            catch (PropBundleException e)
            {
                return e.Message;
            }
        }

        private static string Describe(string folder)
        {
            PropBundle b = PropBundle.Load(folder);
            BlendShapeMesh mesh = b.LoadMesh();
            return b.Name + ": " + mesh.VertexCount + " vertices, sections " + string.Join(", ", b.Sections) + ", blend shapes " +
                   (b.BlendShapes.Length == 0 ? "none" : string.Join(", ", b.BlendShapes)) +
                   (b.ModelPath == null ? "; not trained yet (no model)" : "; trained");
        }
    }
}
