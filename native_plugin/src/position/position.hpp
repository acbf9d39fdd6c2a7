// The prop's position from depth (python/vrprop/track/position.py): the predicted mesh, turned
// and shaped by the network, is moved sideways until its drawn silhouette's centroid is the
// segmented pixels', and along its ray until cast depths match the measured ones.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"

namespace vrp {

struct PositionOptions {
  int window = 12;        // half-side (pixels) of the square around the centroid whose depths are sampled
  int min_samples = 5;    // fewer depth samples (or ray hits) than this: no answer
  int max_rays = 64;      // rays cast at the mesh per step
  double min_depth = 0.01;  // metres: a prop origin nearer than this is no answer
};

// A mesh's edges, each listed once (vertex indices, lower first), and whether an odd number of
// its faces share it. The silhouette is drawn from these, a shared edge once (its two crossings
// of the fill cancel); build them once per mesh and pass them to the overloads that take them.
struct MeshEdges {
  std::vector<std::array<int32_t, 2>> ends;
  std::vector<uint8_t> odd;
};
MeshEdges mesh_edges(const Faces& faces);

// Position (metres, camera frame) of a mesh whose vertices `cam_verts` are already turned into the
// camera's orientation (V, 3), from its segmented pixels `mask` (CV_8U, nonzero = prop) and `depth`
// (CV_32F metres, 0 = none); nullopt without enough depth (or for other image types).
std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options = {});
// The same with the mesh's edges already listed (edges = mesh_edges(faces), built once per mesh):
// the per-frame call.
std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const MeshEdges& edges,
                                                   const Intrinsics& k, const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options = {});

// Depth (camera z) of the first hit of rays from the camera centre along `directions` (N, 3) with
// the mesh (vertices in camera coordinates); NaN where a ray misses (Moller-Trumbore).
Eigen::VectorXd ray_mesh_depths(const Vertices& directions, const Vertices& cam_verts, const Faces& faces);

// The mesh's silhouette (CV_8U 0/1) in a frame of rows x cols: the reference's single cv2.fillPoly
// call over all faces (quarter-pixel vertices, shift 2), pixel for pixel as opencv-python 4.12
// draws it. It fills the parity of all the faces' edges, so a closed mesh's is mostly its wireframe.
// Empty if a vertex is nearer than 1 mm (there the reference's projection is no silhouette either).
cv::Mat draw_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols);

// Centroid (u, v) of the drawn silhouette; nullopt if a vertex is behind the camera or it misses the frame.
// (cv2.moments(binaryImage=True)'s arithmetic, to the bit.)
std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   int rows, int cols);
// `edges` must be mesh_edges(faces).
std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces, const MeshEdges& edges,
                                                   const Intrinsics& k, int rows, int cols);

}  // namespace vrp
