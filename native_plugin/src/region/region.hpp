// The region choice (python/vrprop/track/region.py), a stage of its own: of the connected regions
// the colour LUT found, those that may be the prop, best ranked first (the tracker fits the prop to
// each, and `choose` keeps the one the fitted prop agrees with best: agreement/).
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

namespace vrp {

constexpr uint8_t kBackground = 255;  // the section maps' value for "no section"

// Whether the kBackgroundRun labels from `labels` are all kBackground: scans of a section map skip
// runs of background a word at a time (most of a frame is background).
constexpr int kBackgroundRun = 8;
static_assert(kBackground == 0xFF, "all_background compares whole bytes of 0xFF");
inline bool all_background(const uint8_t* labels) {
  uint64_t word;
  std::memcpy(&word, labels, sizeof word);
  return word == ~uint64_t{0};
}

struct RegionOptions {
  int join = 2;               // pixels: gaps this wide between a region's parts are closed
  int section_pixels = 10;    // pixels a section needs in a region to count as shown there
  int min_pixels = 30;        // regions smaller than this are never judged by depth
  double depth_jump = 0.1;    // metres: more than a prop's own steps (a handle), less than prop to wall
  double part_jump = 0.03;    // metres: regions parted at these finer steps are candidates too
  double same_region = 0.9;   // a finer region overlapping a candidate by more IoU than this is that one
  int ring = 6;               // pixels around a region whose depths tell whether it occludes its surroundings
  double size_margin = 1.25;  // the RMS spread may exceed the prop's radius by this (noise, perspective)
  double area_margin = 1.25;  // ... and the pixels the disc of its radius at its depth (the box covers <= 0.69 of it)
  int candidates = 3;         // regions fitted per frame at most: the prop, and the likeliest impostors
  int candidate_pixels = 30;  // smaller regions are never candidates (too few pixels to fit the prop to)
  double switch_margin = 0.1; // another region takes the track only when it agrees this much better
  int parts = 3;              // prop-sized parts of merged regions (too large, or a colour twice), fitted as candidates
  int part_seeds = 8;         // the largest one-colour patches of such regions a part grows from
  double part_reach = 1.5;    // a part: the patches reaching within this many prop radii of its seed's centre
                              // (image and depth); the prop's centre is within one radius of any of its points
  double crease_deg = 40.0;   // degrees between surface normals that part two surfaces of one colour (a block's
                              // face against the prop's); 0: patches are parted by colour and depth steps only
  int crease_px = 4;          // pixels: normals are taken across twice this and compared this far to each side
                              // (depth comes in millimetre steps, ~1.5 pixels at 0.5 m)
  int crease_smooth = 2;      // pixels: depth is averaged over the square of this radius first (sensor noise)
};

// Pixels whose 3x3 neighbourhood spans more than `jump` metres, and pixels without depth.
cv::Mat depth_edges(const cv::Mat& depth, double jump);

// python: iou. Intersection over union of two CV_8U masks (0 when both are empty).
double iou(const cv::Mat& a, const cv::Mat& b);

// The pinhole camera the creases are measured with: focal length and principal point, pixels.
struct Pinhole {
  double focal_px, cx, cy;
};

// CV_8U (255 at a crease) over `window` of the frame: pixels where the surface turns by more than
// crease_deg, from the normals crease_px to either side (in a row or a column) of the depth
// (CV_32F metres, 0 = none) averaged over crease_smooth; the same answer as region.py's `creases`
// for the whole frame.
cv::Mat creases(const cv::Mat& depth, const Pinhole& camera, const RegionOptions& options, const cv::Rect& window);

class RegionChooser {
 public:
  // radius (metres) and focal_px enable the depth rules; with the principal point `centre` (cx, cy)
  // too, patches are parted at creases.
  RegionChooser(int n_sections, const RegionOptions& options, std::optional<double> radius, std::optional<double> focal_px,
                std::optional<std::array<double, 2>> centre = std::nullopt);

  // The regions that may be the prop, best ranked first, at most `limit` (options.candidates when
  // negative): out[i] is `sections` (CV_8U) with every segmented pixel outside region i set to
  // kBackground (out's Mats are reused); with depth, then the regions found when parted at the finer
  // part_jump that are not already there, then the prop-sized parts of merged regions (too large to
  // be the prop, or showing a colour in two patches; see region.py). Impossible regions are left out
  // unless all are (then colour alone ranks them). depth: CV_32F metres or empty. Works inside the
  // segmented pixels' bounding box `bbox` (u0, v0, u1, v1), the same answer as the whole frame.
  // Returns how many candidates were written.
  // keep: the box (u0, v0, u1, v1) of the region the track followed last frame, or null; when no
  // candidate reaches into it, the region holding most segmented pixels there is a candidate too.
  // wider: then the regions next in rank, up to this many per depth step, not already there (a wider
  // search); *first (when given) is set to how many candidates come before those.
  int candidates(const cv::Mat& sections, const cv::Mat& depth, const int bbox[4], std::vector<cv::Mat>& out,
                 int limit = -1, const std::array<int, 4>* keep = nullptr, int wider = 0, int* first = nullptr) const;

 private:
  // The connected regions when regions do not reach across depth steps over `jump` (window coordinates).
  struct Components {
    cv::Mat labels, stats;
    std::vector<int64_t> score;  // sections shown, then pixels; label 0 (the background) -1
    std::vector<int> counts;     // segmented pixels per label
  };
  Components components(const cv::Mat& sections, const cv::Mat& fg, const cv::Mat& depth_full, const cv::Rect& window,
                        double jump) const;
  // The best `limit` of the regions `c` (masks of `fg`, window coordinates); depth_full empty: colour alone.
  std::vector<cv::Mat> ranked_regions(const Components& c, const cv::Mat& fg, const cv::Mat& depth_full,
                                      const cv::Rect& window, int limit) const;
  // Prop-sized parts (window masks) of the regions among the best `limit` by score of `c` (the regions
  // at part_jump) that are too large to be the prop or show a colour in two patches, the `parts` best
  // scoring (region.py: RegionChooser.parts).
  std::vector<cv::Mat> parts(const Components& c, const cv::Mat& sections, const cv::Mat& fg,
                             const cv::Mat& depth_full, const cv::Rect& window, int limit) const;
  // One colour's connected pixels of a region, parted at creases (region.py: RegionChooser._patches).
  // box: the region's (window coordinates), grown by crease_band() + 1; bounds: the patch's box in
  // it, and mask its pixels there.
  struct Patch {
    int pixels, region, section;
    cv::Rect box, bounds;
    cv::Mat mask;
  };
  // Region `label`'s patches of at least candidate_pixels, each colour's in turn.
  std::vector<Patch> patches_of(int label, const Components& c, const cv::Mat& sections, const cv::Mat& fg,
                                const cv::Mat& depth_full, const cv::Rect& window) const;
  // In patch.box: where the prop could reach from the patch (region.py: _near).
  cv::Mat near_patch(const Patch& patch, const cv::Mat& depth, const cv::Rect& window) const;
  // In seed.box: the seed grown by the largest touching patches of colours it does not show yet,
  // while one reaches `near` (region.py: _grown).
  cv::Mat grown_part(const Patch& seed, const std::vector<Patch>& patches, const cv::Mat& near) const;
  // Pixels beside a crease or a depth step that `creases` marks (region.py: crease_band).
  int crease_band() const { return 2 * options_.crease_px + options_.crease_smooth; }
  // The square that dilates a mask across that band.
  cv::Mat crease_band_kernel() const { return cv::Mat::ones(2 * crease_band() + 1, 2 * crease_band() + 1, CV_8U); }
  // Region `label`'s pixels with depth: their box grown by `ring`, median depth, and whether they
  // spread further, or are more, than the prop could show at that depth; nullopt with fewer than
  // min_pixels depths.
  struct Extent {
    cv::Rect box;
    double z;
    bool too_large;
  };
  std::optional<Extent> extent(int label, const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                               const cv::Mat& depth) const;
  // Sections shown (at least section_pixels) then pixels, of the pixels of `mask` (window masks).
  int64_t section_score(const cv::Mat& mask, const cv::Mat& sections) const;
  // The region's mask of `fg`: with depth, grown by a pixel (its own pixels on the depth edge).
  static cv::Mat mask_of(const cv::Mat& labels, int label, const cv::Mat& fg, bool with_depth);
  // Region labels in the reference's order: the possible ones by score (or, when none is, all by score).
  std::vector<int> ranked(const std::vector<int64_t>& score, const std::vector<int>& counts, int limit,
                          const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg, const cv::Mat& depth) const;
  // Too large for the prop at its depth, or flat (see region.py).
  bool impossible(int label, const cv::Mat& labels, const cv::Mat& stats, const cv::Mat& fg,
                  const std::vector<int>& counts, const cv::Mat& depth) const;
  int n_sections_;
  RegionOptions options_;
  std::optional<double> radius_, focal_px_;
  std::optional<std::array<double, 2>> centre_;
};

// The section map with every segmented pixel outside `near` (CV_8U mask: the fitted prop's
// surroundings) cleared, into `out`: clutter its region merged with, which the fit need not explain.
void trim(const cv::Mat& sections, const cv::Mat& near, cv::Mat& out);

// The candidate to follow: the best agreeing, except that the one the track is on (`incumbent`,
// or -1) keeps it unless another agrees better by switch_margin.
int choose(const std::vector<double>& agreements, int incumbent, double switch_margin);

}  // namespace vrp
