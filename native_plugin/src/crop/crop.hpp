// The network's input crop (python/vrprop/track/crop.py): a square around the segmented pixels'
// centroid (its side from the bundle's crop rule), black outside the frame, resized with
// INTER_AREA, then classified by the colour LUT and flattened to the section colours.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/image.hpp"
#include "segment/segment.hpp"

namespace vrp {

struct CropBox {
  int u0 = 0, v0 = 0, side = 0;   // top-left pixel and side, frame pixels
};

// The square of `side` around the centroid, its corner rounded to whole pixels.
CropBox crop_box(const Eigen::Vector2d& centroid, int side);

// Frame pixel coordinates of the crop's centre (the ray the network's rotation is relative to).
Eigen::Vector2d crop_centre(const CropBox& box);

// Builds the network input of one prop, reusing its buffers from frame to frame.
class CropMaker {
 public:
  CropMaker(const PropBundle& bundle);

  // (size, size) CV_8UC3 RGB: the flattened crop, valid until the next call.
  const cv::Mat& network_input(const ColourView& colour, const CropBox& box, const ColourLut& lut);

 private:
  int size_;
  std::vector<std::array<uint8_t, 3>> palette_;   // section -> RGB, as the reference rounds it
  cv::Mat region_, resized_, flat_;
};

}  // namespace vrp
