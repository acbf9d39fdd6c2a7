// Golden tracking data (native_plugin/tests/data/tracking/<prop>/, written by
// python -m vrprop.track.golden): what the Python reference computed at each stage of each frame.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bundle/bundle.hpp"
#include "core/image.hpp"
#include "refine/refine.hpp"

namespace vrp::golden {

using json = nlohmann::json;

constexpr float kDepthScale = 0.001f;  // golden depth PNGs are uint16 millimetres

struct Prop {
  std::string name;
  std::filesystem::path folder;
  json doc;
};

// The names of the props with golden data under `root`, sorted (none when it has none).
inline std::vector<std::string> prop_names(const char* root) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(root))
    if (entry.is_directory() && std::filesystem::exists(entry.path() / "golden.json"))
      names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// One prop's golden data under `root` (a prop without frames throws, as props() says why).
inline Prop prop(const char* root, const std::string& name) {
  const auto folder = std::filesystem::path(root) / name;
  std::ifstream in(folder / "golden.json");
  Prop p{name, folder, json::parse(in)};
  if (p.doc.at("frames").empty()) throw std::runtime_error((folder / "golden.json").string() + ": no frames");
  return p;
}

// Every prop with golden data under `root`: the evaluation-style frames by default, VRP_TEST_CLUTTER_DIR for
// frames among clutter. The data ships in the repository, so finding no prop, or a prop without frames, throws:
// a test looping over them would otherwise pass having compared nothing.
inline std::vector<Prop> props(const char* root = VRP_TEST_TRACKING_DIR) {
  std::vector<Prop> out;
  for (const std::string& name : prop_names(root)) out.push_back(prop(root, name));
  if (out.empty()) throw std::runtime_error(std::string("no golden data under ") + root);
  return out;
}

inline std::string bundle_folder(const std::string& prop) { return std::string(VRP_TEST_PROPS_DIR) + "/" + prop; }

inline cv::Mat image(const Prop& p, const json& frame, const char* key) {
  const std::filesystem::path path = p.folder / frame.at(key).get<std::string>();
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) throw std::runtime_error("cannot read " + path.string());
  return image;
}

// The frame's depth in metres, as the tracker converts uint16 millimetres.
inline cv::Mat depth_metres(const Prop& p, const json& frame) {
  const cv::Mat mm = image(p, frame, "depth");
  cv::Mat m(mm.size(), CV_32F);
  for (int v = 0; v < mm.rows; ++v)
    for (int u = 0; u < mm.cols; ++u) m.at<float>(v, u) = static_cast<float>(mm.at<uint16_t>(v, u)) * kDepthScale;
  return m;
}

// A view of a BGR image as cv::imread returns it.
inline ColourView bgr_view(const cv::Mat& bgr) {
  ColourView v;
  v.data = bgr.data, v.width = bgr.cols, v.height = bgr.rows, v.stride = bgr.step[0];
  v.channels = 3, v.red = 2, v.green = 1, v.blue = 0;
  return v;
}

inline Intrinsics intrinsics(const Prop& p) {
  const json& k = p.doc.at("intrinsics");
  return {k.at("fx").get<double>(), k.at("fy").get<double>(), k.at("cx").get<double>(), k.at("cy").get<double>(),
          k.at("width").get<int>(), k.at("height").get<int>()};
}

inline Eigen::Matrix3d matrix(const json& rows) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = rows.at(static_cast<size_t>(r)).at(static_cast<size_t>(c)).get<double>();
  return m;
}

inline std::vector<float> floats(const json& values) {
  std::vector<float> out;
  for (const json& v : values) out.push_back(v.get<float>());
  return out;
}

inline Pose pose(const json& j) {
  Pose p;
  p.R = matrix(j.at("R"));
  for (int i = 0; i < 3; ++i) p.t[i] = j.at("t").at(static_cast<size_t>(i)).get<double>();
  p.weights = floats(j.at("weights"));
  return p;
}

// RMS distance (metres) between the prop's vertices placed by two poses.
inline double rms_vertex_m(const PropModel& model, const Pose& a, const Pose& b) {
  const Vertices va = (model.deformed(a.weights) * a.R.transpose()).rowwise() + a.t.transpose();
  const Vertices vb = (model.deformed(b.weights) * b.R.transpose()).rowwise() + b.t.transpose();
  return std::sqrt((va - vb).rowwise().squaredNorm().mean());
}

inline double rotation_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180.0 / 3.14159265358979323846;
}

}  // namespace vrp::golden
