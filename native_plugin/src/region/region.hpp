// The region choice (python/vrprop/track/region.py), a stage of its own: of the connected regions
// the colour LUT found, the one that is the prop.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

namespace vrp {

constexpr uint8_t kBackground = 255;  // the section maps' value for "no section"

struct RegionOptions {
  int join = 2;               // pixels: gaps this wide between a region's parts are closed
  int section_pixels = 10;    // pixels a section needs in a region to count as shown there
  int min_pixels = 30;        // regions smaller than this are never judged by depth
  double depth_jump = 0.1;    // metres: more than a prop's own steps (a handle), less than prop to wall
  int ring = 6;               // pixels around a region whose depths tell whether it occludes its surroundings
  double size_margin = 1.25;  // the RMS spread may exceed the prop's radius by this (noise, perspective)
};

// Pixels whose 3x3 neighbourhood spans more than `jump` metres, and pixels without depth.
cv::Mat depth_edges(const cv::Mat& depth, double jump);

class RegionChooser {
 public:
  // radius (metres) and focal_px enable the depth rules.
  RegionChooser(int n_sections, const RegionOptions& options, std::optional<double> radius, std::optional<double> focal_px);

  // Sets every segmented pixel of `sections` (CV_8U) outside the prop's region to kBackground.
  // depth: CV_32F metres or empty. Works inside the segmented pixels' bounding box `bbox`
  // (u0, v0, u1, v1), which gives the same answer as the whole frame.
  void keep_prop_region(cv::Mat& sections, const cv::Mat& depth, const int bbox[4]) const;

 private:
  // The label of the best-scoring region that is not impossible (or, when all are, the best).
  int best_possible(const std::vector<int64_t>& score, const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                    const std::vector<int>& counts, const cv::Mat& depth) const;
  // Too large for the prop at its depth, or flat (see region.py).
  bool impossible(int label, const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                  const std::vector<int>& counts, const cv::Mat& depth) const;
  int n_sections_;
  RegionOptions options_;
  std::optional<double> radius_, focal_px_;
};

}  // namespace vrp
