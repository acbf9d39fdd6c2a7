#include "crop/crop.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace vrp {

CropBox crop_box(const Eigen::Vector2d& centroid, int side) {
  return {static_cast<int>(std::floor(centroid[0] - side / 2.0 + 0.5)),
          static_cast<int>(std::floor(centroid[1] - side / 2.0 + 0.5)), side};
}

Eigen::Vector2d crop_centre(const CropBox& box) {
  return {box.u0 + box.side / 2.0 - 0.5, box.v0 + box.side / 2.0 - 0.5};
}

CropMaker::CropMaker(const PropBundle& bundle) : size_(bundle.input_size) {
  for (const Section& s : bundle.sections) {
    std::array<uint8_t, 3> c{};
    for (size_t k = 0; k < 3; ++k) c[k] = static_cast<uint8_t>(std::nearbyint(s.color[k] * 255));  // Python's round()
    palette_.push_back(c);
  }
}

const cv::Mat& CropMaker::network_input(const ColourView& colour, const CropBox& box, const ColourLut& lut) {
  region_.create(box.side, box.side, CV_8UC3);
  region_.setTo(cv::Scalar::all(0));
  const int su0 = std::max(box.u0, 0), sv0 = std::max(box.v0, 0);
  const int su1 = std::min(box.u0 + box.side, colour.width), sv1 = std::min(box.v0 + box.side, colour.height);
  for (int v = sv0; v < sv1; ++v) {
    uint8_t* out = region_.ptr<uint8_t>(v - box.v0) + 3 * (su0 - box.u0);
    const uint8_t* px = colour.pixel(su0, v);
    for (int u = su0; u < su1; ++u, px += colour.channels, out += 3)
      out[0] = px[colour.red], out[1] = px[colour.green], out[2] = px[colour.blue];
  }
  const cv::Mat& crop = box.side == size_ ? region_ : resized_;
  if (box.side != size_) cv::resize(region_, resized_, cv::Size(size_, size_), 0, 0, cv::INTER_AREA);
  flat_.create(size_, size_, CV_8UC3);
  for (int v = 0; v < size_; ++v) {
    const uint8_t* in = crop.ptr<uint8_t>(v);
    uint8_t* out = flat_.ptr<uint8_t>(v);
    for (int u = 0; u < size_; ++u, in += 3, out += 3) {
      const uint8_t s = lut(in[0], in[1], in[2]);
      const std::array<uint8_t, 3> c = s < palette_.size() ? palette_[s] : std::array<uint8_t, 3>{0, 0, 0};
      out[0] = c[0], out[1] = c[1], out[2] = c[2];
    }
  }
  return flat_;
}

}  // namespace vrp
