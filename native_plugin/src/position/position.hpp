// The prop's position from depth (python/vrprop/track/position.py): the predicted mesh, turned
// and shaped by the network, is moved sideways until its drawn silhouette's centroid is the
// segmented pixels', and along its ray until cast depths match the measured ones.
#pragma once

#include <optional>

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

// Position (metres, camera frame) of a mesh whose vertices `cam_verts` are already turned into the
// camera's orientation (V, 3), from its segmented pixels `mask` (CV_8U, nonzero = prop) and `depth`
// (CV_32F metres, 0 = none); nullopt without enough depth.
std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options = {});

// Depth (camera z) of the first hit of rays from the camera centre along `directions` (N, 3) with
// the mesh (vertices in camera coordinates); NaN where a ray misses (Moller-Trumbore).
Eigen::VectorXd ray_mesh_depths(const Vertices& directions, const Vertices& cam_verts, const Faces& faces);

// The mesh's silhouette (CV_8U 0/1) in a frame of rows x cols, drawn at quarter-pixel precision
// (cv::fillPoly with shift 2, as the reference).
cv::Mat draw_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols);

// Centroid (u, v) of the drawn silhouette; nullopt if a vertex is behind the camera or it misses the frame.
std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   int rows, int cols);

}  // namespace vrp
