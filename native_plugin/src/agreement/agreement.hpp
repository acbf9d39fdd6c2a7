// How well a fitted prop agrees with the region it was fitted to (python/vrprop/track/agreement.py):
// what the region choice picks candidates by, and the published confidence.
//   agreement = overlap x labels x fit quality, each 0..1:
//   overlap: segmented pixels inside the fitted pose's silhouette, over the silhouette together
//     with the region's pixels within kNearPx of it (clutter the region merged with further away
//     does not count against it, nor do silhouette pixels hidden by something nearer; those the
//     camera sees past count kSeenThroughWeight times);
//   labels: of those shared pixels, the share whose section is the one the pose shows there;
//   fit quality: 1 - residual / fit_cap of the refinement (kUnrefinedFitQuality without one).
// 0.85-0.9: the whole silhouette segmented in its colours' places, fitting within a millimetre; 0.6: a
// typical good track; 0.3: half the silhouette unsegmented with nothing nearer over it (in shadow,
// say) or a loose fit (a hand in front hides what it covers: not counted); below 0.15: the pose does not
// explain the region.
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"

namespace vrp {

constexpr double kUnrefinedFitQuality = 0.5;  // a pose placed by depth but not fitted to it
constexpr int kNearPx = 8;                    // region pixels this near the silhouette, outside it, count against it
constexpr double kOccluderMarginM = 0.01;     // a silhouette pixel whose depth lies this far in front of the posed
                                              // mesh is hidden (fingers over a box: 1-3 cm; noise, a face's mean depth: < 1 cm)
constexpr int kSeenThroughWeight = 4;         // a silhouette pixel seen through counts this many times against the pose: a
                                              // wrong turn drawing a handle over the table shows the table behind it

// Per pixel, the section the mesh shows there (CV_8U; faces filled one by one at quarter-pixel
// precision, far to near by their mean depth), kBackground elsewhere. face_sections: (F) section
// of each face. Nothing is drawn if a vertex is nearer than 1 mm. drawn_depth (may be null): set to
// the mean depth of the face shown per pixel (CV_32F), 0 elsewhere (python: depth_shown).
// drawn_box (may be null): set to a box every drawn pixel lies in (empty when nothing is drawn),
// which the functions below take as `within` to look there alone.
cv::Mat rendered_sections(const Vertices& cam_verts, const Faces& faces, const std::vector<uint8_t>& face_sections,
                          const Intrinsics& k, int rows, int cols, cv::Mat* drawn_depth = nullptr,
                          cv::Rect* drawn_box = nullptr);

// The silhouette's pixels outside the region (`sections`) whose measured depth (CV_32F metres)
// lies over margin_m in front of the posed mesh there (`drawn_depth`): something nearer hides the
// prop (CV_8U mask). within (may be null): a box holding every drawn pixel (the same answer).
cv::Mat hidden(const cv::Mat& sections, const cv::Mat& drawn, const cv::Mat& drawn_depth, const cv::Mat& depth,
               double margin_m = kOccluderMarginM, const cv::Rect* within = nullptr);

// The silhouette's pixels outside the region whose measured depth lies over margin_m behind the
// posed mesh: the camera sees past where the prop would be (CV_8U mask; within as for hidden).
cv::Mat seen_through(const cv::Mat& sections, const cv::Mat& drawn, const cv::Mat& drawn_depth, const cv::Mat& depth,
                     double margin_m = kOccluderMarginM, const cv::Rect* within = nullptr);

// (overlap, labels) of a segmentation and the sections a pose shows, both CV_8U section maps;
// hidden_px (CV_8U mask, may be null): silhouette pixels that do not count (hidden); seen_through_px
// (may be null): those that count kSeenThroughWeight times (seen_through). within (may be null): a
// box holding every drawn pixel (the same answer, without finding the silhouette's box).
std::pair<double, double> overlap_and_labels(const cv::Mat& sections, const cv::Mat& drawn, int near_px = kNearPx,
                                             const cv::Mat* hidden_px = nullptr, const cv::Mat* seen_through_px = nullptr,
                                             const cv::Rect* within = nullptr);

// 1 - residual / fit_cap clamped to 0..1; kUnrefinedFitQuality without a residual (nullopt or NaN).
double fit_quality(std::optional<double> residual_m, double fit_cap_m);

// The pixels within near_px (a square) of the sections a pose shows (CV_8U mask): what the agreement
// judges; region pixels further away count neither for nor against it.
// within (may be null): a box holding every drawn pixel (the same mask, dilated around it alone).
cv::Mat near_silhouette(const cv::Mat& drawn, int near_px = kNearPx, const cv::Rect* within = nullptr);

// 0..1: how well the fitted prop, showing `drawn` (rendered_sections), explains its region.
double agreement(const cv::Mat& sections, const cv::Mat& drawn, std::optional<double> residual_m, double fit_cap_m,
                 const cv::Mat* hidden_px = nullptr, const cv::Mat* seen_through_px = nullptr,
                 const cv::Rect* within = nullptr);

// Each face's section (the section of its first vertex: every face lies in one section).
std::vector<uint8_t> face_sections_of(const PropModel& model);

}  // namespace vrp
