#include "white_balance/white_balance.hpp"

#include <algorithm>
#include <cmath>

namespace vrp {

namespace {

double lower_median(std::vector<double>& values) {
  auto middle = values.begin() + static_cast<std::ptrdiff_t>((values.size() - 1) / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

std::array<std::array<uint8_t, 256>, 3> gain_tables(const std::array<double, 3>& gains) {
  std::array<std::array<uint8_t, 256>, 3> tables{};
  for (int c = 0; c < 3; ++c)
    for (int x = 0; x < 256; ++x)  // nearbyint: half to even, as numpy's rint
      tables[c][x] = static_cast<uint8_t>(std::clamp(std::nearbyint(x * gains[c]), 0.0, 255.0));
  return tables;
}

}  // namespace

std::vector<Eigen::Vector3d> paper_points(const BoardSpec& b) {
  const double s = b.marker_length_m, sep = b.marker_separation_m, pitch = s + sep;
  const double w = b.markers_x * s + (b.markers_x - 1) * sep, h = b.markers_y * s + (b.markers_y - 1) * sep;
  std::vector<Eigen::Vector3d> points;
  for (int j = 0; j < b.markers_y; ++j)
    for (int i = 0; i + 1 < b.markers_x; ++i) points.emplace_back(i * pitch + s + sep / 2 - w / 2, j * pitch + s / 2 - h / 2, 0.0);
  for (int i = 0; i < b.markers_x; ++i)
    for (int j = 0; j + 1 < b.markers_y; ++j) points.emplace_back(i * pitch + s / 2 - w / 2, j * pitch + s + sep / 2 - h / 2, 0.0);
  return points;
}

std::optional<std::array<double, 3>> gains_from_white(const std::array<double, 3>& white) {
  if (*std::min_element(white.begin(), white.end()) < kWhiteMinLevel) return std::nullopt;
  const double mean = (white[0] + white[1] + white[2]) / 3;
  std::array<double, 3> gains{};
  for (int c = 0; c < 3; ++c) {
    gains[c] = mean / white[c];
    if (gains[c] > kWhiteMaxGain || gains[c] < 1 / kWhiteMaxGain) return std::nullopt;
  }
  return gains;
}

WhiteBalance::WhiteBalance(const BoardSpec& board, const Intrinsics& k) : points_(paper_points(board)), k_(k) {
  tables_ = gain_tables(gains_);
}

WhiteBalanceEstimate WhiteBalance::measure(const ColourView& colour, const std::optional<Eigen::Isometry3d>& T_world_camera) {
  WhiteBalanceEstimate e;
  e.gains = gains_;
  if (!T_world_camera) return e;
  const Eigen::Isometry3d T_cw = T_world_camera->inverse();
  std::array<std::vector<double>, 3> channels;
  for (const Eigen::Vector3d& p : points_) {
    const Eigen::Vector3d c = T_cw * p;
    if (!(c.z() > 0)) continue;
    const double u = std::nearbyint(k_.fx * c.x() / c.z() + k_.cx), v = std::nearbyint(k_.fy * c.y() / c.z() + k_.cy);
    if (u < 0 || v < 0 || u >= colour.width || v >= colour.height) continue;
    const uint8_t* px = colour.pixel(static_cast<int>(u), static_cast<int>(v));
    channels[0].push_back(px[colour.red]), channels[1].push_back(px[colour.green]), channels[2].push_back(px[colour.blue]);
  }
  e.samples = static_cast<int>(channels[0].size());
  if (e.samples < kWhiteMinSamples) return e;
  const std::array<double, 3> white{lower_median(channels[0]), lower_median(channels[1]), lower_median(channels[2])};
  const std::optional<std::array<double, 3>> gains = gains_from_white(white);
  if (!gains) return e;
  gains_ = *gains;
  tables_ = gain_tables(gains_);
  e.measured = true;
  e.gains = gains_;
  return e;
}

ColourView WhiteBalance::apply(const ColourView& colour, std::vector<uint8_t>& out) const {
  if (gains_[0] == 1 && gains_[1] == 1 && gains_[2] == 1) return colour;
  const size_t row = static_cast<size_t>(colour.width) * 3;
  out.resize(row * static_cast<size_t>(colour.height));
  for (int v = 0; v < colour.height; ++v) {
    uint8_t* o = out.data() + row * static_cast<size_t>(v);
    for (int u = 0; u < colour.width; ++u) {
      const uint8_t* px = colour.pixel(u, v);
      o[3 * u] = tables_[0][px[colour.red]], o[3 * u + 1] = tables_[1][px[colour.green]], o[3 * u + 2] = tables_[2][px[colour.blue]];
    }
  }
  ColourView balanced;
  balanced.data = out.data(), balanced.width = colour.width, balanced.height = colour.height, balanced.stride = row;
  balanced.channels = 3, balanced.red = 0, balanced.green = 1, balanced.blue = 2;
  return balanced;
}

}  // namespace vrp
