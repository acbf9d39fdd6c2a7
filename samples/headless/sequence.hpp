// A recorded RGB-D sequence in the format of samples/README.md ("vrprop-sequence" 1): sequence.json
// with the intrinsics, the board, the props and their bundles, and per frame a colour PNG and a
// 16-bit depth PNG.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vrprop.h"

namespace sequence {

// A sequence that cannot be used: the message names the file and the field.
struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Board {
  std::string dictionary;
  uint32_t markers_x = 0, markers_y = 0, first_marker_id = 0;
  float marker_length_m = 0, marker_separation_m = 0;
};

struct Prop {
  std::string name;
  std::filesystem::path bundle;  // resolved: an existing folder
};

struct FrameFiles {
  uint64_t index = 0;
  uint64_t timestamp_ns = 0;      // the capture clock of the sequence (ns; only differences matter)
  std::filesystem::path color, depth;
  std::optional<vrp_pose> headset_pose;  // T_world_headset, when the recording carries the headset's tracking
};

struct Sequence {
  std::filesystem::path folder;
  vrp_intrinsics intrinsics{};
  double depth_scale_m = 0.001;
  double fps = 30;
  bool has_board = false;
  Board board;
  std::vector<Prop> props;
  std::vector<FrameFiles> frames;
};

// Reads sequence.json. A prop's bundle is the path the file gives (relative to the sequence), else
// <props_dir>/<name> when props_dir is given; neither existing is an Error naming both.
Sequence read(const std::filesystem::path& folder, const std::filesystem::path& props_dir);

// One frame's pixels: colour as BGR8, depth as 16-bit units of depth_scale_m. An unreadable or
// missized image is an Error naming the file.
struct Images {
  cv::Mat bgr, depth;
};
Images load(const Sequence& s, const FrameFiles& f);

// The headset-to-camera extrinsic of `vrprop calibrate hand-eye` (extrinsic.json: headset_to_camera
// {position, orientation}); an Error naming the file and field.
vrp_pose read_extrinsic(const std::filesystem::path& file);

}  // namespace sequence
