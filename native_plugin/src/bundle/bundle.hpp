// Prop bundles (prop.json + mesh.glb + model.onnx), read and validated once at tracker creation:
// the native twin of python/vrprop/props/bundle.py. A bad bundle is a vrp::Error with
// VRP_ERROR_BAD_BUNDLE whose message names the file and the field.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vrp {

// Pinhole camera (OpenCV convention: x right, y down, z forward; pixel centres at integers).
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
};

using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Faces = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

// A prop's mesh: V(w) = vertices + sum_k w_k blend_shapes[k] (python: PropModel).
struct PropModel {
  std::string name;
  Vertices vertices;                      // (V, 3) metres, model frame; float32 in the file
  Faces faces;                            // (F, 3) counter-clockwise seen from outside
  std::vector<int32_t> vertex_sections;   // (V) section index of each vertex
  std::vector<Vertices> blend_shapes;     // n of (V, 3) offsets at weight 1
  std::vector<std::string> blend_shape_names;
  std::vector<std::string> section_names;  // the glb's material of each primitive, in order

  int n_weights() const { return static_cast<int>(blend_shapes.size()); }
  // The vertices for weights w (n_weights of them), computed in float32 as the Python reference does.
  Vertices deformed(const std::vector<float>& w) const;
  // Largest distance of a vertex from the origin over every blend-shape extreme (python: prop_radius).
  double radius() const;
};

struct Gaussian {
  Eigen::Vector3d mean;
  Eigen::Matrix3d covariance;
};

struct Section {
  std::string name;
  std::array<double, 3> color{};          // 0-1, the colour the network sees it flattened to
  std::vector<Gaussian> gmm;              // its colour mixture (prop.json segmentation.gmm)
};

struct CropRule {
  bool fixed = false;   // "fixed": side pixels; "silhouette": scale x RMS spread, at least min_side
  int side = 384;
  double scale = 5.0;
  int min_side = 32;
  int side_for(double spread) const;
};

struct PropBundle {
  std::string folder;
  std::string name;
  PropModel model;
  std::vector<Section> sections;
  std::vector<double> weight_mean, weight_std;   // un-standardise the network's weights
  int input_size = 96;
  CropRule crop;
  double threshold = 2.0;
  std::string model_path;                         // folder/model.onnx
};

// Reads folder/prop.json, folder/mesh.glb and checks that folder/model.onnx exists. Throws
// vrp::Error(VRP_ERROR_BAD_BUNDLE or VRP_ERROR_IO) naming the file and the field.
PropBundle load_bundle(const std::string& folder);

// Reads a mesh.glb written by python/vrprop/props/gltf.py (one primitive per section).
PropModel read_glb(const std::string& path, const std::string& name);

}  // namespace vrp
