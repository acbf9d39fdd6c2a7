// How well a fitted prop agrees with the region it was fitted to (python/vrprop/track/agreement.py):
// what the region choice picks candidates by, and the published confidence.
//   agreement = silhouette IoU (segmented pixels vs the fitted pose's silhouette) x fit quality
//   (1 - residual / fit_cap of the refinement; kUnrefinedFitQuality without one), both 0..1.
// 0.9: the whole silhouette segmented and fitting within a millimetre; 0.6: a typical good track;
// 0.3: half the prop hidden or a loose fit; below 0.15: the pose does not explain the region.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"

namespace vrp {

constexpr double kUnrefinedFitQuality = 0.5;  // a pose placed by depth but not fitted to it

// The mesh's silhouette (CV_8U 0/1, rows x cols): the union of its triangles, each filled on its
// own at quarter-pixel precision (the reference's per-triangle cv2.fillPoly). Empty if a vertex is
// nearer than 1 mm.
cv::Mat filled_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols);

// IoU of the segmented pixels (sections != kBackground) and the mesh's silhouette.
double silhouette_iou(const cv::Mat& sections, const Vertices& cam_verts, const Faces& faces, const Intrinsics& k);

// 1 - residual / fit_cap clamped to 0..1; kUnrefinedFitQuality without a residual (nullopt or NaN).
double fit_quality(std::optional<double> residual_m, double fit_cap_m);

double agreement(const cv::Mat& sections, const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                 std::optional<double> residual_m, double fit_cap_m);

}  // namespace vrp
