// White balance (python/vrprop/track/white_balance.py): the colour of the board's white paper made
// neutral before segmentation. Once localisation has the board this frame, the pixels at the paper
// between its markers say how the camera renders white: per channel, the lower median over the
// points in view gives w, and the gains mean(w) / w_c make it grey at its own brightness (exposure
// is left alone). The gains are kept from the last frame that measured them and applied through
// one 256-entry table per channel, as the reference does.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "bundle/bundle.hpp"
#include "core/image.hpp"
#include "localisation/localisation.hpp"

namespace vrp {

constexpr int kWhiteMinSamples = 12;         // paper points in view: fewer, and props or hands covering some would sway the median
constexpr double kWhiteMinLevel = 40.0;      // a darker "white" is paper in shadow or something lying on it
constexpr double kWhiteMaxGain = 2.0;        // a channel needing more than 2x (or less than 1/2) is not paper under another light

struct WhiteBalanceEstimate {
  bool measured = false;                 // this frame's paper points gave the gains
  std::array<double, 3> gains{1, 1, 1};  // RGB gains in use: this frame's, else the last measured, else ones
  int samples = 0;                       // paper points read this frame
};

// World points (z = 0) at the middle of each gap between neighbouring markers.
std::vector<Eigen::Vector3d> paper_points(const BoardSpec& board);

// Gains that make `white` (RGB) grey at its mean level; none when it is no usable white.
std::optional<std::array<double, 3>> gains_from_white(const std::array<double, 3>& white);

class WhiteBalance {
 public:
  WhiteBalance(const BoardSpec& board, const Intrinsics& k);
  // T_world_camera: this frame's pose from the board, when found.
  WhiteBalanceEstimate measure(const ColourView& colour, const std::optional<Eigen::Isometry3d>& T_world_camera);
  // The frame with the gains applied, as tightly packed RGB8 in `out` (reused); the input itself
  // while the gains are all one.
  ColourView apply(const ColourView& colour, std::vector<uint8_t>& out) const;
  const std::array<double, 3>& gains() const { return gains_; }

 private:
  std::vector<Eigen::Vector3d> points_;
  Intrinsics k_;
  std::array<double, 3> gains_{1, 1, 1};
  std::array<std::array<uint8_t, 256>, 3> tables_{};
};

}  // namespace vrp
