#include "network/network.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <onnxruntime_cxx_api.h>

#include "core/errors.hpp"

namespace vrp {
namespace {

constexpr int kRotationEntries = 9;

// One ONNX Runtime environment for the process: ORT wants a single Env shared by its sessions.
Ort::Env& ort_env() {
  static Ort::Env env(ORT_LOGGING_LEVEL_WARNING, "vrprop");
  return env;
}

// A model dimension fits when it is the expected size or left dynamic (<= 0).
bool fits(int64_t dim, int64_t expected) { return dim <= 0 || dim == expected; }

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

}  // namespace

Eigen::Matrix3d ray_rotation(double u, double v, const Intrinsics& k) {
  Eigen::Vector3d d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  d /= d.norm();
  const Eigen::Vector3d axis(-d[1], d[0], 0.0);  // z x d
  const double s = axis.norm(), c = d[2];
  const Eigen::Vector3d unit = s > 1e-12 ? Eigen::Vector3d(axis / std::max(s, 1e-12)) : Eigen::Vector3d(1, 0, 0);
  Eigen::Matrix3d K;
  K << 0, -unit[2], unit[1], unit[2], 0, -unit[0], -unit[1], unit[0], 0;
  return Eigen::Matrix3d::Identity() + s * K + (1 - c) * (K * K);
}

Eigen::Matrix3d project_so3(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d u = svd.matrixU(), vt = svd.matrixV().transpose();
  const double d = (u * vt).determinant() < 0 ? -1.0 : 1.0;
  return u * Eigen::Vector3d(1, 1, d).asDiagonal() * vt;
}

struct Network::Impl {
  const PropBundle& bundle;
  Intrinsics k;
  Ort::Session session{nullptr};
  Ort::MemoryInfo memory = Ort::MemoryInfo::CreateCpu(OrtArenaAllocator, OrtMemTypeDefault);
  std::string input_name, output_name;
  std::vector<float> input, output;
  Ort::Value input_tensor{nullptr}, output_tensor{nullptr};
  NetworkOutput result;

  Impl(const PropBundle& b, const Intrinsics& intrinsics, int threads) : bundle(b), k(intrinsics) {
    Ort::SessionOptions options;
    options.SetIntraOpNumThreads(threads);
    options.SetInterOpNumThreads(1);
    options.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_ALL);
    try {
      session = Ort::Session(ort_env(), b.model_path.c_str(), options);
    } catch (const Ort::Exception& e) {
      throw Error(VRP_ERROR_INFERENCE, b.model_path + ": ONNX Runtime cannot load it: " + e.what());
    }
    check_shapes();
    const int s = b.input_size;
    const int64_t in_shape[4] = {1, 3, s, s};
    const int64_t out_shape[2] = {1, kRotationEntries + b.model.n_weights()};
    input.assign(static_cast<size_t>(3 * s * s), 0.0f);
    output.assign(static_cast<size_t>(out_shape[1]), 0.0f);
    input_tensor = Ort::Value::CreateTensor<float>(memory, input.data(), input.size(), in_shape, 4);
    output_tensor = Ort::Value::CreateTensor<float>(memory, output.data(), output.size(), out_shape, 2);
  }

  void check_shapes() {
    Ort::AllocatorWithDefaultOptions allocator;
    if (session.GetInputCount() != 1 || session.GetOutputCount() < 1)
      throw Error(VRP_ERROR_BAD_BUNDLE, bundle.model_path + ": expected one input and an output, got " +
                                            std::to_string(session.GetInputCount()) + " inputs");
    input_name = session.GetInputNameAllocated(0, allocator).get();
    output_name = session.GetOutputNameAllocated(0, allocator).get();
    const auto in = session.GetInputTypeInfo(0).GetTensorTypeAndShapeInfo().GetShape();
    const auto out = session.GetOutputTypeInfo(0).GetTensorTypeAndShapeInfo().GetShape();
    const int s = bundle.input_size, n = kRotationEntries + bundle.model.n_weights();
    if (in.size() != 4 || !fits(in[0], 1) || !fits(in[1], 3) || !fits(in[2], s) || !fits(in[3], s))
      throw Error(VRP_ERROR_BAD_BUNDLE, bundle.model_path + ": input shape " + shape_text(in) + " does not fit prop.json: " +
                                            "network.input_size " + std::to_string(s) + " (expected [1, 3, " +
                                            std::to_string(s) + ", " + std::to_string(s) + "])");
    if (out.size() != 2 || !fits(out[0], 1) || !fits(out[1], n))
      throw Error(VRP_ERROR_BAD_BUNDLE, bundle.model_path + ": output shape " + shape_text(out) + " does not fit prop.json: " +
                                            std::to_string(bundle.model.n_weights()) + " blend_shapes (expected [1, " +
                                            std::to_string(n) + "])");
  }

  void fill_input(const cv::Mat& flat) {
    const int s = bundle.input_size;
    const size_t plane = static_cast<size_t>(s) * static_cast<size_t>(s);
    for (int v = 0; v < s; ++v) {
      const uint8_t* px = flat.ptr<uint8_t>(v);
      for (int u = 0; u < s; ++u, px += 3) {
        const size_t i = static_cast<size_t>(v) * static_cast<size_t>(s) + static_cast<size_t>(u);
        for (size_t c = 0; c < 3; ++c) input[c * plane + i] = static_cast<float>(px[c]) / 255.0f;
      }
    }
  }

  void infer() {
    const char* in_names[] = {input_name.c_str()};
    const char* out_names[] = {output_name.c_str()};
    try {
      session.Run(Ort::RunOptions{nullptr}, in_names, &input_tensor, 1, out_names, &output_tensor, 1);
    } catch (const Ort::Exception& e) {
      throw Error(VRP_ERROR_INFERENCE, bundle.model_path + ": inference failed: " + e.what());
    }
  }

  void decode(const CropBox& box) {
    Eigen::Matrix3d m;
    for (int i = 0; i < kRotationEntries; ++i) m(i / 3, i % 3) = output[static_cast<size_t>(i)];
    const Eigen::Vector2d c = crop_centre(box);
    result.raw = output;
    result.R = ray_rotation(c[0], c[1], k) * project_so3(m);
    result.weights.resize(static_cast<size_t>(bundle.model.n_weights()));
    for (size_t j = 0; j < result.weights.size(); ++j) {
      const double w = bundle.weight_mean[j] + bundle.weight_std[j] * output[kRotationEntries + j];
      result.weights[j] = static_cast<float>(std::clamp(w, 0.0, 1.0));
    }
  }
};

Network::Network(const PropBundle& bundle, const Intrinsics& k, int intra_op_threads)
    : impl_(std::make_unique<Impl>(bundle, k, intra_op_threads)) {}
Network::~Network() = default;

const NetworkOutput& Network::run(const cv::Mat& flat, const CropBox& box) {
  impl_->fill_input(flat);
  impl_->infer();
  impl_->decode(box);
  return impl_->result;
}

}  // namespace vrp
