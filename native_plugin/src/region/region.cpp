#include "region/region.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <opencv2/imgproc.hpp>

namespace vrp {
namespace {

constexpr int64_t kShownWeight = int64_t{1} << 40;  // sections shown outrank any pixel count
constexpr double kPi = 3.14159265358979323846;

// The median as numpy computes it for float32 values: the mean of the two middle ones, in float32.
float median_of(std::vector<float>& values) {
  const size_t n = values.size(), mid = n / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  const float upper = values[mid];
  if (n % 2) return upper;
  const float lower = *std::max_element(values.begin(), values.begin() + static_cast<long>(mid));
  return (lower + upper) / 2.0f;
}

// depth_edges(depth, jump) at the pixels of `grown` (a window of the frame) only, set to 0 there:
// the same test (3x3 max minus 3x3 min of the measured depths, beyond the frame ignored), without
// filtering the whole frame.
void clear_depth_edges(cv::Mat& grown, const cv::Mat& depth, const cv::Rect& window, double jump) {
  const float limit = static_cast<float>(jump);   // numpy compares float32 with a Python float in float32
  const float inf = std::numeric_limits<float>::infinity();
  for (int v = 0; v < grown.rows; ++v) {
    uint8_t* g = grown.ptr<uint8_t>(v);
    const int y = v + window.y;
    for (int u = 0; u < grown.cols; ++u) {
      if (!g[u]) continue;
      const int x = u + window.x;
      if (!(depth.at<float>(y, x) > 0)) { g[u] = 0; continue; }
      float high = -inf, low = inf;
      for (int dy = std::max(0, y - 1); dy <= std::min(depth.rows - 1, y + 1); ++dy) {
        const float* row = depth.ptr<float>(dy);
        for (int dx = std::max(0, x - 1); dx <= std::min(depth.cols - 1, x + 1); ++dx) {
          high = std::max(high, row[dx]);
          if (row[dx] > 0) low = std::min(low, row[dx]);
        }
      }
      if (high - low > limit) g[u] = 0;
    }
  }
}

}  // namespace

double iou(const cv::Mat& a, const cv::Mat& b) {
  const int either = cv::countNonZero(a | b);
  return either > 0 ? static_cast<double>(cv::countNonZero(a & b)) / either : 0.0;
}

cv::Mat depth_edges(const cv::Mat& depth, double jump) {
  cv::Mat near = depth.clone();
  near.setTo(std::numeric_limits<float>::infinity(), depth <= 0);
  const cv::Mat square = cv::Mat::ones(3, 3, CV_8U);
  cv::Mat high, low;
  cv::dilate(depth, high, square);
  cv::erode(near, low, square);
  cv::Mat edges = (high - low) > jump;
  edges.setTo(255, depth <= 0);
  return edges;
}

cv::Mat creases(const cv::Mat& depth, const Pinhole& camera, const RegionOptions& o, const cv::Rect& window) {
  const int s = o.crease_px, r = o.crease_smooth, width = depth.cols, height = depth.rows;
  const cv::Rect frame(0, 0, width, height);
  // The averaged depth where the window's normals need it (2 s around), from rows of sums r around.
  const cv::Rect zs = cv::Rect(window.x - 2 * s, window.y - 2 * s, window.width + 4 * s, window.height + 4 * s) & frame;
  const cv::Rect rows = cv::Rect(zs.x, zs.y - r, zs.width, zs.height + 2 * r) & frame;
  const int zw = zs.width, zh = zs.height, rh = rows.height, k = 2 * r + 1;
  // Sums first term to last, as the reference adds (a term beyond the frame or without depth is 0).
  std::vector<double> row_total(static_cast<size_t>(rh) * zw), row_count(row_total.size());
  std::vector<double> value(static_cast<size_t>(zw + 2 * r)), valid(value.size());
  for (int j = 0; j < rh; ++j) {
    const float* d = depth.ptr<float>(rows.y + j);
    for (int i = 0; i < zw + 2 * r; ++i) {
      const int x = zs.x - r + i;
      const bool known = x >= 0 && x < width && d[x] > 0;
      value[static_cast<size_t>(i)] = known ? double(d[x]) : 0.0, valid[static_cast<size_t>(i)] = known ? 1.0 : 0.0;
    }
    double* total = &row_total[static_cast<size_t>(j) * zw];
    double* count = &row_count[static_cast<size_t>(j) * zw];
    for (int i = 0; i < zw; ++i) {
      double t = 0, c = 0;
      for (int m = 0; m < k; ++m) t += value[static_cast<size_t>(i + m)], c += valid[static_cast<size_t>(i + m)];
      total[i] = t, count[i] = c;
    }
  }
  // The points of the averaged depth, in the reference's order of operations.
  std::vector<double> px(static_cast<size_t>(zh) * zw), py(px.size()), pz(px.size());
  for (int y = 0; y < zh; ++y) {
    const int j0 = std::max(rows.y, zs.y + y - r) - rows.y, j1 = std::min(rows.y + rh - 1, zs.y + y + r) - rows.y;
    for (int x = 0; x < zw; ++x) {
      double t = 0, c = 0;
      for (int j = j0; j <= j1; ++j)
        t += row_total[static_cast<size_t>(j) * zw + x], c += row_count[static_cast<size_t>(j) * zw + x];
      const double d = c > 0 ? t / c : 0.0;
      const size_t at = static_cast<size_t>(y) * zw + x;
      px[at] = (zs.x + x - camera.cx) * d / camera.focal_px, py[at] = (zs.y + y - camera.cy) * d / camera.focal_px, pz[at] = d;
    }
  }
  // Normals where the window's creases compare them (s around); length -1 where unknown.
  const cv::Rect ns = cv::Rect(window.x - s, window.y - s, window.width + 2 * s, window.height + 2 * s) & frame;
  const int nw = ns.width;
  std::vector<double> nx(static_cast<size_t>(ns.height) * nw, 0.0), ny(nx.size(), 0.0), nz(nx.size(), 0.0);
  std::vector<double> length(nx.size(), -1.0);
  const auto in_zs = [&](int x, int y) { return static_cast<size_t>(y - zs.y) * zw + static_cast<size_t>(x - zs.x); };
  for (int y = std::max(ns.y, s); y < std::min(ns.y + ns.height, height - s); ++y)
    for (int x = std::max(ns.x, s); x < std::min(ns.x + nw, width - s); ++x) {
      const size_t left = in_zs(x - s, y), right = in_zs(x + s, y), up = in_zs(x, y - s), down = in_zs(x, y + s);
      if (!(pz[left] > 0 && pz[right] > 0 && pz[up] > 0 && pz[down] > 0)) continue;
      const double du0 = px[right] - px[left], du1 = py[right] - py[left], du2 = pz[right] - pz[left];
      const double dv0 = px[down] - px[up], dv1 = py[down] - py[up], dv2 = pz[down] - pz[up];
      const double n0 = du1 * dv2 - du2 * dv1, n1 = du2 * dv0 - du0 * dv2, n2 = du0 * dv1 - du1 * dv0;
      const size_t at = static_cast<size_t>(y - ns.y) * nw + static_cast<size_t>(x - ns.x);
      nx[at] = n0, ny[at] = n1, nz[at] = n2, length[at] = std::sqrt(n0 * n0 + n1 * n1 + n2 * n2);
    }
  const double cos_max = std::cos(o.crease_deg * (kPi / 180.0));
  const auto turned = [&](int xa, int ya, int xb, int yb) {  // both known and more than crease_deg apart
    if (!frame.contains({xa, ya}) || !frame.contains({xb, yb})) return false;
    const size_t a = static_cast<size_t>(ya - ns.y) * nw + static_cast<size_t>(xa - ns.x);
    const size_t b = static_cast<size_t>(yb - ns.y) * nw + static_cast<size_t>(xb - ns.x);
    if (length[a] < 0 || length[b] < 0) return false;
    return nx[a] * nx[b] + ny[a] * ny[b] + nz[a] * nz[b] < cos_max * length[a] * length[b];
  };
  cv::Mat out(window.size(), CV_8U, cv::Scalar(0));
  for (int y = window.y; y < window.y + window.height; ++y) {
    uint8_t* row = out.ptr<uint8_t>(y - window.y);
    for (int x = window.x; x < window.x + window.width; ++x)
      if (turned(x - s, y, x + s, y) || turned(x, y - s, x, y + s)) row[x - window.x] = 255;
  }
  return out;
}

RegionChooser::RegionChooser(int n_sections, const RegionOptions& options, std::optional<double> radius,
                             std::optional<double> focal_px, std::optional<std::array<double, 2>> centre)
    : n_sections_(n_sections), options_(options), radius_(radius), focal_px_(focal_px), centre_(centre) {}

int RegionChooser::candidates(const cv::Mat& sections_full, const cv::Mat& depth_full, const int bbox[4],
                              std::vector<cv::Mat>& out, int limit, const std::array<int, 4>* keep, int wider,
                              int* first) const {
  const RegionOptions& o = options_;
  limit = limit < 0 ? o.candidates : limit;
  wider = std::max(wider, 0);
  if (first) *first = 0;
  // Every rule looks at most this far beyond the segmented pixels (the join, the ring, the last dilation).
  const int margin = o.join + o.ring + 2;
  const cv::Rect window = cv::Rect(bbox[0] - margin, bbox[1] - margin, bbox[2] - bbox[0] + 2 * margin,
                                   bbox[3] - bbox[1] + 2 * margin) & cv::Rect(0, 0, sections_full.cols, sections_full.rows);
  if (window.empty() || limit <= 0) return 0;
  const cv::Mat sections = sections_full(window);
  const bool use_depth = !depth_full.empty() && radius_ && focal_px_;
  const cv::Mat fg = sections != kBackground;
  const cv::Mat depth = use_depth ? depth_full : cv::Mat();
  const auto known_among = [&](const cv::Mat& m, const std::vector<cv::Mat>& masks, size_t count) {
    for (size_t i = 0; i < count; ++i)
      if (iou(m, masks[i]) > o.same_region) return true;
    return false;
  };
  const Components coarse_regions = components(sections, fg, depth, window, o.depth_jump);
  std::vector<cv::Mat> regions = ranked_regions(coarse_regions, fg, depth, window, limit + wider);
  // The ranking's first `limit` do not depend on how many are asked for; the rest are the wider search's.
  std::vector<cv::Mat> further(std::make_move_iterator(regions.begin() + std::min<size_t>(regions.size(), limit)),
                               std::make_move_iterator(regions.end()));
  regions.resize(std::min<size_t>(regions.size(), limit));
  if (use_depth) {  // a block of the prop's colours just in front of or behind it merges with it at the coarser step
    const size_t coarse = regions.size();
    const Components fine_regions = components(sections, fg, depth_full, window, o.part_jump);
    std::vector<cv::Mat> fine = ranked_regions(fine_regions, fg, depth_full, window, limit + wider);
    for (size_t f = 0; f < fine.size(); ++f) {
      if (static_cast<int>(f) >= limit) further.push_back(std::move(fine[f]));
      else if (!known_among(fine[f], regions, coarse)) regions.push_back(std::move(fine[f]));
    }
    for (cv::Mat& part : parts(fine_regions, sections, fg, depth_full, window, limit)) {
      bool known = false;
      for (size_t i = 0; i < regions.size() && !known; ++i) known = iou(part, regions[i]) > o.same_region;
      if (!known) regions.push_back(std::move(part));
    }
  }
  if (keep) {  // a search of the whole frame must not drop the track's own region
    const cv::Rect box = (cv::Rect((*keep)[0], (*keep)[1], (*keep)[2] - (*keep)[0], (*keep)[3] - (*keep)[1]) & window) -
                         window.tl();
    bool reached = false;
    for (const cv::Mat& r : regions) reached = reached || (!box.empty() && cv::countNonZero(r(box)) > 0);
    if (!reached && !box.empty()) {
      const Components& c = coarse_regions;
      std::vector<int> inside(c.counts.size(), 0);
      for (int v = box.y; v < box.y + box.height; ++v)
        for (int u = box.x; u < box.x + box.width; ++u)
          if (fg.at<uint8_t>(v, u)) ++inside[static_cast<size_t>(c.labels.at<int32_t>(v, u))];
      inside[0] = 0;
      const auto best = std::max_element(inside.begin(), inside.end());  // the first of equals, as numpy's argmax
      if (*best > 0) regions.push_back(mask_of(c.labels, static_cast<int>(best - inside.begin()), fg, use_depth));
    }
  }
  if (first) *first = static_cast<int>(regions.size());
  for (cv::Mat& region : further) {  // the coarse ones, then the fine ones, each not already there
    if (!known_among(region, regions, regions.size())) regions.push_back(std::move(region));
  }
  if (out.size() < regions.size()) out.resize(regions.size());
  for (size_t i = 0; i < regions.size(); ++i) {
    out[i].create(sections_full.size(), CV_8U);
    out[i].setTo(kBackground);
    sections.copyTo(out[i](window), regions[i]);
  }
  return static_cast<int>(regions.size());
}

RegionChooser::Components RegionChooser::components(const cv::Mat& sections, const cv::Mat& fg, const cv::Mat& depth_full,
                                                   const cv::Rect& window, double jump) const {
  const int k = 2 * options_.join + 1;
  cv::Mat grown;
  cv::dilate(fg, grown, cv::Mat::ones(k, k, CV_8U));
  if (!depth_full.empty()) clear_depth_edges(grown, depth_full, window, jump);  // prop and clutter touch only in the image
  Components c;
  cv::Mat centres;
  const int n = cv::connectedComponentsWithStats(grown, c.labels, c.stats, centres, 8, CV_32S);
  std::vector<int> per_section(static_cast<size_t>(n * n_sections_), 0);
  c.counts.assign(static_cast<size_t>(n), 0);
  for (int v = 0; v < sections.rows; ++v) {
    const uint8_t* s = sections.ptr<uint8_t>(v);
    const int32_t* l = c.labels.ptr<int32_t>(v);
    for (int u = 0; u < sections.cols; ++u)
      if (s[u] != kBackground) {
        ++per_section[static_cast<size_t>(l[u] * n_sections_ + s[u])];
        ++c.counts[static_cast<size_t>(l[u])];
      }
  }
  c.score.resize(static_cast<size_t>(n));
  for (int label = 0; label < n; ++label) {
    int shown = 0;
    for (int s = 0; s < n_sections_; ++s)
      shown += per_section[static_cast<size_t>(label * n_sections_ + s)] >= options_.section_pixels;
    // No segmented pixel: a ring the dilation left beyond a depth edge, not a region.
    c.score[static_cast<size_t>(label)] = c.counts[static_cast<size_t>(label)] == 0
        ? -1 : shown * kShownWeight + c.counts[static_cast<size_t>(label)];
  }
  c.score[0] = -1;  // label 0 is the background
  return c;
}

cv::Mat RegionChooser::mask_of(const cv::Mat& labels, int label, const cv::Mat& fg, bool with_depth) {
  cv::Mat keep = labels == label;
  if (with_depth) cv::dilate(keep, keep, cv::Mat::ones(3, 3, CV_8U));  // its own pixels on the depth edge join it again
  return fg & keep;
}

std::vector<cv::Mat> RegionChooser::ranked_regions(const Components& c, const cv::Mat& fg, const cv::Mat& depth_full,
                                                   const cv::Rect& window, int limit) const {
  const bool use_depth = !depth_full.empty();
  const cv::Mat depth = use_depth ? cv::Mat(depth_full(window)) : cv::Mat();
  std::vector<cv::Mat> regions;
  for (int label : ranked(c.score, c.counts, limit, c.labels, c.stats, fg, depth))
    regions.push_back(mask_of(c.labels, label, fg, use_depth));
  return regions;
}

std::vector<cv::Mat> RegionChooser::parts(const Components& c, const cv::Mat& sections, const cv::Mat& fg,
                                          const cv::Mat& depth_full, const cv::Rect& window, int limit) const {
  const RegionOptions& o = options_;
  const cv::Mat depth = depth_full(window);
  std::vector<int> order(c.score.size() - 1);
  std::iota(order.begin(), order.end(), 1);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return c.score[static_cast<size_t>(a)] > c.score[static_cast<size_t>(b)]; });
  if (static_cast<int>(order.size()) > limit) order.resize(static_cast<size_t>(std::max(0, limit)));
  order.erase(std::remove_if(order.begin(), order.end(), [&](int l) { return c.score[static_cast<size_t>(l)] < 0; }),
              order.end());

  std::map<int, cv::Mat> in_patch;  // per region parted: its pixels in some patch, in its box
  std::vector<Patch> patches;       // of the regions parted
  for (int label : order) {
    if (c.counts[static_cast<size_t>(label)] < o.min_pixels) continue;
    const auto found = extent(label, c.labels, c.stats, fg, depth);
    if (!found) continue;
    std::vector<Patch> own = patches_of(label, c, sections, fg, depth_full, window);
    std::vector<int> per_section(static_cast<size_t>(n_sections_), 0);
    bool repeated = false;  // a colour shown in two patches
    for (const Patch& p : own) repeated = repeated || ++per_section[static_cast<size_t>(p.section)] > 1;
    if (!found->too_large && !repeated) continue;
    cv::Mat& covered = in_patch[label];
    covered = cv::Mat::zeros(own.empty() ? cv::Size() : own.front().box.size(), CV_8U);
    for (Patch& p : own) {
      covered(p.bounds) |= p.mask;
      patches.push_back(std::move(p));
    }
  }
  std::stable_sort(patches.begin(), patches.end(), [](const Patch& a, const Patch& b) { return a.pixels > b.pixels; });

  const cv::Mat band_kernel = crease_band_kernel();
  struct Cut { cv::Rect box; cv::Mat mask; int pixels; int64_t score; };  // mask: in box (window coordinates)
  std::vector<Cut> cut;
  for (size_t seed = 0; seed < patches.size() && static_cast<int>(seed) < o.part_seeds; ++seed) {
    const Patch& patch = patches[seed];
    const cv::Rect& box = patch.box;
    const cv::Mat near = near_patch(patch, depth, window);
    const cv::Mat grown = grown_part(patch, patches, near);
    cv::Mat touching;
    cv::dilate(grown, touching, band_kernel);
    const cv::Mat joined = grown | (touching & ~in_patch[patch.region]);
    const cv::Mat local = mask_of(c.labels(box), patch.region, fg(box), true) & near & joined;
    const int pixels = cv::countNonZero(local);
    bool known = false;
    for (size_t i = 0; i < cut.size() && !known; ++i) {  // IoU where both can hold pixels: their boxes' overlap
      const cv::Rect both = box & cut[i].box;
      const int shared = both.empty() ? 0 : cv::countNonZero(local(both - box.tl()) & cut[i].mask(both - cut[i].box.tl()));
      const int either = pixels + cut[i].pixels - shared;
      known = either > 0 && static_cast<double>(shared) / either > o.same_region;
    }
    if (!known) cut.push_back({box, local, pixels, section_score(local, sections(box))});
  }
  std::vector<size_t> best(cut.size());
  std::iota(best.begin(), best.end(), size_t{0});
  std::stable_sort(best.begin(), best.end(), [&](size_t a, size_t b) { return cut[a].score > cut[b].score; });
  std::vector<cv::Mat> out;
  for (size_t i = 0; i < best.size() && static_cast<int>(i) < o.parts; ++i) {
    out.push_back(cv::Mat::zeros(fg.size(), CV_8U));
    cut[best[i]].mask.copyTo(out.back()(cut[best[i]].box));
  }
  return out;
}

std::vector<RegionChooser::Patch> RegionChooser::patches_of(int label, const Components& c, const cv::Mat& sections,
                                                            const cv::Mat& fg, const cv::Mat& depth_full,
                                                            const cv::Rect& window) const {
  const RegionOptions& o = options_;
  // The region's box, grown by the band a part reaches across and the pixel mask_of adds: a search
  // of the whole frame then costs no more per region than a frame tracked.
  const int grow = crease_band() + 1;
  const cv::Rect box = cv::Rect(c.stats.at<int>(label, cv::CC_STAT_LEFT) - grow, c.stats.at<int>(label, cv::CC_STAT_TOP) - grow,
                                c.stats.at<int>(label, cv::CC_STAT_WIDTH) + 2 * grow,
                                c.stats.at<int>(label, cv::CC_STAT_HEIGHT) + 2 * grow) &
                       cv::Rect(0, 0, window.width, window.height);
  const cv::Mat region = (c.labels(box) == label) & fg(box), local_sections = sections(box);
  cv::Mat crease;
  if (o.crease_deg > 0 && centre_)
    crease = creases(depth_full, {*focal_px_, (*centre_)[0], (*centre_)[1]}, o, box + window.tl());
  std::vector<Patch> own;
  for (int s = 0; s < n_sections_; ++s) {
    cv::Mat one = region & (local_sections == s);  // no pixel of a region lies on a part_jump step (components)
    if (!crease.empty()) one.setTo(0, crease);
    cv::Mat patch, stats, centres;
    const int n = cv::connectedComponentsWithStats(one, patch, stats, centres, 8, CV_32S);
    for (int p = 1; p < n; ++p) {
      if (stats.at<int>(p, cv::CC_STAT_AREA) < o.candidate_pixels) continue;
      const cv::Rect bounds(stats.at<int>(p, cv::CC_STAT_LEFT), stats.at<int>(p, cv::CC_STAT_TOP),
                            stats.at<int>(p, cv::CC_STAT_WIDTH), stats.at<int>(p, cv::CC_STAT_HEIGHT));
      own.push_back({stats.at<int>(p, cv::CC_STAT_AREA), label, s, box, bounds, patch(bounds) == p});
    }
  }
  return own;
}

cv::Mat RegionChooser::near_patch(const Patch& patch, const cv::Mat& depth, const cv::Rect& window) const {
  const RegionOptions& o = options_;
  const cv::Rect& box = patch.box;
  const cv::Point at = patch.bounds.tl() + box.tl();  // of the patch's mask, in the window
  double su = 0, sv = 0;  // full-frame coordinates, as the reference sums them
  std::vector<float> depths;
  for (int v = 0; v < patch.mask.rows; ++v)
    for (int u = 0; u < patch.mask.cols; ++u)
      if (patch.mask.at<uint8_t>(v, u))
        su += u + at.x + window.x, sv += v + at.y + window.y, depths.push_back(depth.at<float>(v + at.y, u + at.x));
  const double mean_u = su / double(depths.size()), mean_v = sv / double(depths.size());
  const double z = median_of(depths);
  const double reach_px = o.part_reach * *radius_ * *focal_px_ / z;
  // numpy subtracts and compares float32 depths with Python floats in float32.
  const float z32 = static_cast<float>(z), reach_m = static_cast<float>(o.part_reach * *radius_);
  cv::Mat near(box.size(), CV_8U);
  for (int v = 0; v < box.height; ++v)
    for (int u = 0; u < box.width; ++u) {
      const double du = u + box.x + window.x - mean_u, dv = v + box.y + window.y - mean_v;
      const float d = depth.at<float>(v + box.y, u + box.x);
      near.at<uint8_t>(v, u) = du * du + dv * dv <= reach_px * reach_px && (d <= 0 || std::fabs(d - z32) <= reach_m)
          ? 255 : 0;
    }
  return near;
}

cv::Mat RegionChooser::grown_part(const Patch& seed, const std::vector<Patch>& patches, const cv::Mat& near) const {
  const cv::Mat band_kernel = crease_band_kernel();
  cv::Mat grown = cv::Mat::zeros(seed.box.size(), CV_8U), touching;
  seed.mask.copyTo(grown(seed.bounds));
  std::vector<bool> shown(static_cast<size_t>(n_sections_), false);
  shown[static_cast<size_t>(seed.section)] = true;
  for (;;) {
    cv::dilate(grown, touching, band_kernel);
    const Patch* joining = nullptr;  // the first, so the largest: patches are sorted by size
    for (const Patch& q : patches) {
      if (q.region != seed.region || shown[static_cast<size_t>(q.section)]) continue;
      const cv::Rect& b = q.bounds;  // the test where q lies only: a region may hold dozens of patches
      if (cv::countNonZero(q.mask & touching(b)) > 0 && cv::countNonZero(q.mask & near(b)) > 0) {
        joining = &q;
        break;
      }
    }
    if (!joining) return grown;
    grown(joining->bounds) |= joining->mask;
    shown[static_cast<size_t>(joining->section)] = true;
  }
}

int64_t RegionChooser::section_score(const cv::Mat& mask, const cv::Mat& sections) const {
  std::vector<int> per_section(static_cast<size_t>(n_sections_), 0);
  int pixels = 0;
  for (int v = 0; v < mask.rows; ++v)
    for (int u = 0; u < mask.cols; ++u)
      if (mask.at<uint8_t>(v, u)) ++per_section[sections.at<uint8_t>(v, u)], ++pixels;
  int shown = 0;
  for (int count : per_section) shown += count >= options_.section_pixels;
  return shown * kShownWeight + pixels;
}

std::vector<int> RegionChooser::ranked(const std::vector<int64_t>& score, const std::vector<int>& counts, int limit,
                                       const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                                       const cv::Mat& depth) const {
  // The reference passes over every impossible region (unless all are), orders the rest by score
  // (ties to the lowest label), takes the first and then those big enough to fit to. Judging
  // regions in that order and stopping once `limit` are taken gives the same answer without
  // judging the clutter that could not be taken anyway.
  std::vector<int> order(score.size() - 1);
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i + 1);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return score[static_cast<size_t>(a)] > score[static_cast<size_t>(b)]; });
  const auto take = [&](bool judge) {
    std::vector<int> taken;
    for (int c : order) {
      if (static_cast<int>(taken.size()) >= limit) break;
      if (score[static_cast<size_t>(c)] < 0) continue;
      if (!taken.empty() && counts[static_cast<size_t>(c)] < options_.candidate_pixels) continue;
      if (judge && impossible(c, labels, stats, fg, counts, depth)) continue;
      taken.push_back(c);
    }
    return taken;
  };
  if (depth.empty()) return take(false);
  std::vector<int> possible = take(true);
  return possible.empty() ? take(false) : possible;  // every region impossible: colour alone ranks them
}

int choose(const std::vector<double>& agreements, int incumbent, double switch_margin) {
  if (agreements.empty()) return -1;
  const int best = static_cast<int>(std::max_element(agreements.begin(), agreements.end()) - agreements.begin());
  if (incumbent >= 0 && agreements[static_cast<size_t>(best)] < agreements[static_cast<size_t>(incumbent)] + switch_margin)
    return incumbent;
  return best;
}

std::optional<RegionChooser::Extent> RegionChooser::extent(int label, const cv::Mat& labels, const cv::Mat& stats,
                                                          const cv::Mat& fg, const cv::Mat& depth) const {
  const RegionOptions& o = options_;
  const int x = stats.at<int>(label, cv::CC_STAT_LEFT), y = stats.at<int>(label, cv::CC_STAT_TOP);
  const int bw = stats.at<int>(label, cv::CC_STAT_WIDTH), bh = stats.at<int>(label, cv::CC_STAT_HEIGHT);
  // Its segmented pixels: their extent and their spread.
  int vmin = labels.rows, vmax = -1, umin = labels.cols, umax = -1;
  double su = 0, sv = 0, suu = 0, svv = 0;
  long count = 0;
  for (int v = y; v < y + bh; ++v)
    for (int u = x; u < x + bw; ++u)
      if (labels.at<int32_t>(v, u) == label && fg.at<uint8_t>(v, u)) {
        vmin = std::min(vmin, v), vmax = std::max(vmax, v), umin = std::min(umin, u), umax = std::max(umax, u);
        su += u, sv += v, suu += double(u) * u, svv += double(v) * v, ++count;
      }
  if (count == 0) return std::nullopt;
  const int v0 = std::max(0, vmin - o.ring), v1 = std::min(labels.rows, vmax + o.ring + 1);
  const int u0 = std::max(0, umin - o.ring), u1 = std::min(labels.cols, umax + o.ring + 1);
  const cv::Rect box(u0, v0, u1 - u0, v1 - v0);
  const cv::Mat local = labels(box), d = depth(box), local_fg = fg(box);
  std::vector<float> inside;
  for (int v = 0; v < box.height; ++v)
    for (int u = 0; u < box.width; ++u)
      if (local.at<int32_t>(v, u) == label && local_fg.at<uint8_t>(v, u) && d.at<float>(v, u) > 0)
        inside.push_back(d.at<float>(v, u));
  if (static_cast<int>(inside.size()) < o.min_pixels) return std::nullopt;
  const double z = median_of(inside);
  const double mean_u = su / double(count), mean_v = sv / double(count);
  const double spread = std::sqrt(std::max(0.0, suu / double(count) - mean_u * mean_u) +
                                  std::max(0.0, svv / double(count) - mean_v * mean_v));
  const double disc_px = kPi * std::pow(*radius_ * *focal_px_ / z, 2);
  return Extent{box, z, spread * z / *focal_px_ > o.size_margin * *radius_ || double(count) > o.area_margin * disc_px};
}

bool RegionChooser::impossible(int label, const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                               const std::vector<int>& counts, const cv::Mat& depth) const {
  const RegionOptions& o = options_;
  if (counts[static_cast<size_t>(label)] < o.min_pixels) return false;
  const auto found = extent(label, labels, stats, fg, depth);
  if (!found) return false;
  const cv::Rect& box = found->box;
  const cv::Mat local = labels(box), d = depth(box), local_fg = fg(box);
  cv::Mat ring;
  cv::dilate(local == label, ring, cv::Mat::ones(2 * o.ring + 1, 2 * o.ring + 1, CV_8U));
  // numpy compares float32 depths with a Python float in float32.
  const float far = static_cast<float>(found->z + o.depth_jump), near = static_cast<float>(found->z - o.depth_jump);
  int around = 0, behind = 0, in_front = 0;
  for (int v = 0; v < box.height; ++v)
    for (int u = 0; u < box.width; ++u) {
      const float dv = d.at<float>(v, u);
      if (!ring.at<uint8_t>(v, u) || local.at<int32_t>(v, u) != 0 || local_fg.at<uint8_t>(v, u) || !(dv > 0)) continue;
      ++around, behind += dv > far, in_front += dv < near;
    }
  const bool flat = around >= o.min_pixels && !(behind >= o.min_pixels && behind > in_front);
  return flat || found->too_large;
}

void trim(const cv::Mat& sections, const cv::Mat& near, cv::Mat& out) {
  out.create(sections.size(), CV_8U);
  out.setTo(kBackground);
  sections.copyTo(out, near);
}

}  // namespace vrp
