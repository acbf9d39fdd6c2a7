#include "segment/segment.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/LU>

namespace vrp {
namespace {

constexpr int kLevels = 256;  // one LUT entry per 8-bit channel value: exact

// The channel values [first, last] where a Gaussian's squared Mahalanobis distance can be under
// `limit`: its ellipsoid reaches sqrt(limit * variance) along a channel. One level further the distance
// exceeds the limit by a relative 2/255 at least, far more than float32 rounding. Not finite: every value.
std::array<int, 2> within_threshold(double mean, double variance, double limit) {
  const double half = std::sqrt(limit * std::max(variance, 0.0));
  const double first = std::floor(mean - half) - 1, last = std::ceil(mean + half) + 1;
  if (!std::isfinite(first) || !std::isfinite(last)) return {0, kLevels - 1};
  return {static_cast<int>(std::clamp(first, 0.0, kLevels - 1.0)), static_cast<int>(std::clamp(last, 0.0, kLevels - 1.0))};
}

}  // namespace

std::vector<uint8_t> colour_classes(const std::vector<Section>& sections, double threshold, bool whole_cube) {
  // float32 arithmetic in the reference's order, so the same colours fall on each side of the threshold.
  // Outside the box around its threshold ellipsoid a Gaussian can neither label a colour nor beat a
  // distance under the threshold, so evaluating it only there gives the whole cube's table.
  std::vector<uint8_t> table(static_cast<size_t>(kLevels) * kLevels * kLevels, kBackground);
  std::vector<float> best(table.size(), std::numeric_limits<float>::infinity());
  const float limit = static_cast<float>(threshold * threshold);
  const std::array<int, 2> every_value = {0, kLevels - 1};
  for (size_t s = 0; s < sections.size(); ++s)
    for (const Gaussian& g : sections[s].gmm) {
      const Eigen::Matrix3f P = g.covariance.inverse().cast<float>();
      const float m0 = static_cast<float>(g.mean[0]), m1 = static_cast<float>(g.mean[1]), m2 = static_cast<float>(g.mean[2]);
      const float p01 = 2 * P(0, 1), p02 = 2 * P(0, 2), p12 = 2 * P(1, 2);
      const auto channel = [&](int c) {
        return whole_cube ? every_value : within_threshold(g.mean[c], g.covariance(c, c), threshold * threshold);
      };
      const auto rs = channel(0), gs = channel(1), bs = channel(2);
      for (int r = rs[0]; r <= rs[1]; ++r) {
        const float dr = static_cast<float>(r) - m0;
        for (int gg = gs[0]; gg <= gs[1]; ++gg) {
          const float dg = static_cast<float>(gg) - m1;
          size_t i = (static_cast<size_t>(r) * kLevels + static_cast<size_t>(gg)) * kLevels + static_cast<size_t>(bs[0]);
          for (int b = bs[0]; b <= bs[1]; ++b, ++i) {
            const float db = static_cast<float>(b) - m2;
            const float d2 = P(0, 0) * dr * dr + P(1, 1) * dg * dg + P(2, 2) * db * db + p01 * dr * dg +
                             p02 * dr * db + p12 * dg * db;
            if (d2 < best[i]) {
              best[i] = d2;
              if (d2 < limit) table[i] = static_cast<uint8_t>(s);
            }
          }
        }
      }
    }
  return table;
}

ColourLut::ColourLut(const std::vector<Section>& sections, double threshold)
    : table_(colour_classes(sections, threshold)) {
  coarse_.assign(size_t{1} << (3 * kCoarseBits), 0);
  for (size_t i = 0; i < table_.size(); ++i)
    if (table_[i] != kBackground) {
      const size_t r = i >> 16, g = (i >> 8) & 0xFF, b = i & 0xFF;
      coarse_[((r >> kCoarseShift) << (2 * kCoarseBits)) | ((g >> kCoarseShift) << kCoarseBits) | (b >> kCoarseShift)] = 1;
    }
}

Segmenter::Segmenter(const PropBundle& bundle, const SegmentOptions& options, std::optional<double> focal_px,
                     std::optional<std::array<double, 2>> centre)
    : lut_(bundle.sections, bundle.threshold),
      options_(options),
      region_(static_cast<int>(bundle.sections.size()), options.region, bundle.model.radius(), focal_px, centre),
      n_sections_(static_cast<int>(bundle.sections.size())),
      rois_(bundle.sections.size()),
      section_boxes_(bundle.sections.size()) {}

void Segmenter::reset() { std::fill(rois_.begin(), rois_.end(), std::nullopt); }

Roi Segmenter::classify_in_rois(const ColourView& colour, bool search_all) {
  // The pixels any section searches: the union of the ROIs, or the whole frame for a section without one.
  const Roi frame{0, 0, colour.width, colour.height};
  std::vector<Roi> within(rois_.size());
  for (size_t s = 0; s < rois_.size(); ++s) within[s] = rois_[s] && !search_all ? *rois_[s] : frame;
  Roi area{colour.width, colour.height, 0, 0};
  for (const Roi& r : within)
    area = {std::min(area.u0, r.u0), std::min(area.v0, r.v0), std::max(area.u1, r.u1), std::max(area.v1, r.v1)};
  for (int v = area.v0; v < area.v1; ++v) {
    uint8_t* out = sections_.ptr<uint8_t>(v);
    const uint8_t* px = colour.pixel(area.u0, v);
    for (int u = area.u0; u < area.u1; ++u, px += colour.channels) {
      const uint8_t s = lut_(px[colour.red], px[colour.green], px[colour.blue]);
      if (s == kBackground) continue;
      const Roi& r = within[s];
      if (u >= r.u0 && u < r.u1 && v >= r.v0 && v < r.v1) out[u] = s;
    }
  }
  return area;
}

std::optional<Roi> Segmenter::roi_around(const Box& b, int width, int height) const {
  if (b.count < options_.min_pixels) return std::nullopt;
  const int mu = static_cast<int>((b.u1 - b.u0) * options_.roi_margin) + options_.roi_pad;
  const int mv = static_cast<int>((b.v1 - b.v0) * options_.roi_margin) + options_.roi_pad;
  return Roi{std::max(0, b.u0 - mu), std::max(0, b.v0 - mv), std::min(width, b.u1 + mu), std::min(height, b.v1 + mv)};
}

const std::vector<Segmentation>& Segmenter::candidates(const ColourView& colour, const cv::Mat& depth, bool search_all,
                                                       const std::array<int, 4>* keep, int wider) {
  const int w = colour.width, h = colour.height;
  sections_.create(h, w, CV_8U);
  sections_.setTo(kBackground);
  const Roi area = classify_in_rois(colour, search_all);

  // The segmented pixels' bounding box bounds the region stage's work.
  int bbox[4] = {w, h, 0, 0};
  for (int v = area.v0; v < area.v1; ++v) {
    const uint8_t* row = sections_.ptr<uint8_t>(v);
    for (int u = area.u0; u < area.u1; ++u)
      if (row[u] != kBackground)
        bbox[0] = std::min(bbox[0], u), bbox[1] = std::min(bbox[1], v), bbox[2] = std::max(bbox[2], u + 1),
        bbox[3] = std::max(bbox[3], v + 1);
  }
  candidates_.clear();
  if (bbox[2] <= bbox[0]) return candidates_;
  int first = 0;
  const int n = region_.candidates(sections_, depth, bbox, candidate_sections_, -1, keep, wider, &first);
  for (int i = 0; i < n; ++i) {
    candidates_.push_back(segmentation(candidate_sections_[static_cast<size_t>(i)], bbox));
    candidates_.back().wider = i >= first;
  }
  return candidates_;
}

Segmentation Segmenter::segmentation(const cv::Mat& sections, const int bbox[4]) const {
  Segmentation seg;
  seg.sections = &sections;
  double su = 0, sv = 0;
  for (int v = bbox[1]; v < bbox[3]; ++v) {
    const uint8_t* row = sections.ptr<uint8_t>(v);
    for (int u = bbox[0]; u < bbox[2]; ++u)
      if (row[u] != kBackground) su += u, sv += v, ++seg.count;
  }
  if (seg.count > 0) {
    seg.centroid = {su / seg.count, sv / seg.count};
    double s2 = 0;
    int ub0 = sections.cols, vb0 = sections.rows, ub1 = 0, vb1 = 0;
    for (int v = bbox[1]; v < bbox[3]; ++v) {
      const uint8_t* row = sections.ptr<uint8_t>(v);
      for (int u = bbox[0]; u < bbox[2]; ++u)
        if (row[u] != kBackground) {
          const double du = u - seg.centroid[0], dv = v - seg.centroid[1];
          s2 += du * du + dv * dv;
          ub0 = std::min(ub0, u), vb0 = std::min(vb0, v), ub1 = std::max(ub1, u + 1), vb1 = std::max(vb1, v + 1);
        }
    }
    seg.spread = std::sqrt(s2 / seg.count);
    seg.bbox = {ub0, vb0, ub1, vb1};
  }
  seg.found = seg.count >= options_.min_pixels;
  return seg;
}

void Segmenter::follow(const Segmentation* seg) {
  if (seg == nullptr || seg->sections == nullptr || seg->count == 0) {
    reset();
    return;
  }
  const cv::Mat& sections = *seg->sections;
  const int w = sections.cols, h = sections.rows;
  const auto grow = [](Box& b, int u, int v) {
    b = {std::min(b.u0, u), std::min(b.v0, v), std::max(b.u1, u + 1), std::max(b.v1, v + 1), b.count + 1};
  };
  for (auto& b : section_boxes_) b = {w, h, 0, 0, 0};
  Box whole{w, h, 0, 0, 0};
  for (int v = seg->bbox[1]; v < seg->bbox[3]; ++v) {
    const uint8_t* row = sections.ptr<uint8_t>(v);
    for (int u = seg->bbox[0]; u < seg->bbox[2]; ++u) {
      if (row[u] == kBackground) continue;
      grow(section_boxes_[row[u]], u, v);
      grow(whole, u, v);
    }
  }
  // A section not seen last frame is sought where the prop was: a face turning into view appears
  // beside the others (the whole frame only when the prop is lost, or at the periodic search).
  const std::optional<Roi> prop = roi_around(whole, w, h);
  for (int s = 0; s < n_sections_; ++s) {
    const std::optional<Roi> own = roi_around(section_boxes_[static_cast<size_t>(s)], w, h);
    rois_[static_cast<size_t>(s)] = own ? own : prop;
  }
}

Segmentation Segmenter::segment(const ColourView& colour, const cv::Mat& depth) {
  const std::vector<Segmentation>& found = candidates(colour, depth);
  if (found.empty()) {
    reset();
    sections_.setTo(kBackground);
    Segmentation none;
    none.sections = &sections_;
    return none;
  }
  follow(&found.front());
  return found.front();
}

}  // namespace vrp
