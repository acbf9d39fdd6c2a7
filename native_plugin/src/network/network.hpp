// The network stage (python/vrprop/track/network.py): VRProp-Net+ through ONNX Runtime, one
// session per prop created once, its input and output buffers reused every frame; its outputs
// turned into a camera-frame rotation (the crop's ray x the SO(3) projection) and weights.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"
#include "crop/crop.hpp"

namespace vrp {

struct NetworkOutput {
  std::vector<float> raw;          // 9 rotation entries then the standardised weights
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();   // camera frame
  std::vector<float> weights;      // 0-1
};

// The rotation taking the camera's z axis onto the unit ray through pixel (u, v).
Eigen::Matrix3d ray_rotation(double u, double v, const Intrinsics& k);

// The rotation nearest (Frobenius) to a 3x3 matrix.
Eigen::Matrix3d project_so3(const Eigen::Matrix3d& m);

class Network {
 public:
  // Throws vrp::Error: VRP_ERROR_BAD_BUNDLE when the model's input or output shape does not fit
  // prop.json, VRP_ERROR_INFERENCE when ONNX Runtime cannot load it.
  Network(const PropBundle& bundle, const Intrinsics& k, int intra_op_threads);
  ~Network();
  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;

  // flat: (S, S) CV_8UC3 RGB network input; box: where it was cropped from.
  const NetworkOutput& run(const cv::Mat& flat, const CropBox& box);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vrp
