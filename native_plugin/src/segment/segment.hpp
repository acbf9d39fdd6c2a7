// Segmentation (python/vrprop/track/segment.py): each pixel's colour classified by the prop's
// section GMMs through a 256^3 lookup table, inside per-section ROIs that follow the prop; the
// region stage then ranks the regions that may be the prop, and the ROIs follow the one chosen.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"
#include "core/image.hpp"
#include "region/region.hpp"

namespace vrp {

// The Mahalanobis rule of the reference for every colour (index r << 16 | g << 8 | b): the section of
// the nearest Gaussian under `threshold`, else kBackground. Each Gaussian is evaluated only near its
// threshold ellipsoid, or with `whole_cube` at every colour (the same table; a test holds them equal).
std::vector<uint8_t> colour_classes(const std::vector<Section>& sections, double threshold, bool whole_cube = false);

// RGB -> section index or kBackground: colour_classes, one entry per colour.
class ColourLut {
 public:
  ColourLut(const std::vector<Section>& sections, double threshold);
  uint8_t operator()(uint8_t r, uint8_t g, uint8_t b) const {
    if (!coarse_[(static_cast<size_t>(r >> kCoarseShift) << (2 * kCoarseBits)) |
                 (static_cast<size_t>(g >> kCoarseShift) << kCoarseBits) | (b >> kCoarseShift)])
      return kBackground;
    return table_[(static_cast<size_t>(r) << 16) | (static_cast<size_t>(g) << 8) | b];
  }

 private:
  // The full table is 16 MiB, so a frame's background pixels would each miss the cache; a 32 KiB
  // table of 8x8x8 colour cells that hold any section's colour answers most of them exactly.
  static constexpr int kCoarseBits = 5, kCoarseShift = 8 - kCoarseBits;
  std::vector<uint8_t> table_;
  std::vector<uint8_t> coarse_;
};

struct SegmentOptions {
  double roi_margin = 0.5;  // an ROI is its section's last bounding box grown by this share of its size...
  int roi_pad = 8;          // ...plus these pixels (a small section moves more than its own size)
  int min_pixels = 30;      // fewer segmented pixels than this: the prop (or a section) is not there
  RegionOptions region;
};

struct Roi {
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;  // [u0, u1) x [v0, v1)
};

struct Segmentation {
  const cv::Mat* sections = nullptr;   // CV_8U section index or kBackground (owned by the segmenter)
  bool found = false;                  // at least min_pixels segmented
  int count = 0;
  Eigen::Vector2d centroid{0, 0};      // mean (u, v) of the segmented pixels
  double spread = 0;                   // their RMS distance from the centroid, pixels
  std::array<int, 4> bbox{0, 0, 0, 0}; // u0, v0, u1, v1 of the segmented pixels
  bool wider = false;                  // a candidate only a wider search ranks (RegionChooser::candidates)
};

class Segmenter {
 public:
  // focal_px enables the region stage's depth rules; with the principal point `centre` (cx, cy) too,
  // its creases.
  Segmenter(const PropBundle& bundle, const SegmentOptions& options, std::optional<double> focal_px,
            std::optional<std::array<double, 2>> centre = std::nullopt);

  // The regions that may be the prop (region/), best ranked first, each a Segmentation of its own
  // pixels (valid until the next call). depth: CV_32F metres (0 = none), or empty for none.
  // search_all: classify the whole frame, not only the ROIs (the periodic check of the track).
  // keep: the box of the region followed last frame, or null; wider: then the regions next in rank,
  // up to this many per depth step, marked `wider` (RegionChooser::candidates).
  const std::vector<Segmentation>& candidates(const ColourView& colour, const cv::Mat& depth, bool search_all = false,
                                              const std::array<int, 4>* keep = nullptr, int wider = 0);
  // Next frame's ROIs around this segmentation's sections, and around all of them for a section it
  // lacks (nullptr: the whole frame).
  void follow(const Segmentation* seg);
  // A section map (CV_8U, kept alive by the caller) as a Segmentation: count, centroid, spread,
  // bounding box, its segmented pixels sought inside `bbox` (u0, v0, u1, v1) only.
  Segmentation segmentation(const cv::Mat& sections, const int bbox[4]) const;
  // The first candidate, followed: colour and depth alone choose.
  Segmentation segment(const ColourView& colour, const cv::Mat& depth);
  void reset();
  const std::vector<std::optional<Roi>>& rois() const { return rois_; }
  const ColourLut& lut() const { return lut_; }

 private:
  // Classifies into sections_ (cleared beforehand); returns the box it looked in.
  Roi classify_in_rois(const ColourView& colour, bool search_all);
  struct Box { int u0, v0, u1, v1, count; };
  // Where pixels boxed by `b` are sought next frame; nullopt (the whole frame) with too few of them.
  std::optional<Roi> roi_around(const Box& b, int width, int height) const;

  ColourLut lut_;
  SegmentOptions options_;
  RegionChooser region_;
  int n_sections_;
  std::vector<std::optional<Roi>> rois_;
  cv::Mat sections_;                        // every section's classified pixels in its ROI
  std::vector<cv::Mat> candidate_sections_;  // per candidate: its region's pixels of sections_
  std::vector<Segmentation> candidates_;
  std::vector<Box> section_boxes_;
};

}  // namespace vrp
