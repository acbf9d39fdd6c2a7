#include "agreement/agreement.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "region/region.hpp"

namespace vrp {
namespace {

constexpr double kNearPlane = 1e-3;  // metres: nearer vertices project nowhere sensible
constexpr int kSubPixelBits = 2;     // quarter pixels, as the reference draws
constexpr double kSubPixelScale = 1 << kSubPixelBits;

}  // namespace

cv::Mat filled_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols) {
  cv::Mat drawn = cv::Mat::zeros(rows, cols, CV_8U);
  if ((cam_verts.col(2).array() <= kNearPlane).any()) return drawn;
  std::vector<cv::Point> projected(static_cast<size_t>(cam_verts.rows()));
  for (Eigen::Index i = 0; i < cam_verts.rows(); ++i)  // np.round (half to even) of quarter pixels
    projected[static_cast<size_t>(i)] = {
        static_cast<int>(std::nearbyint((k.fx * cam_verts(i, 0) / cam_verts(i, 2) + k.cx) * kSubPixelScale)),
        static_cast<int>(std::nearbyint((k.fy * cam_verts(i, 1) / cam_verts(i, 2) + k.cy) * kSubPixelScale))};
  cv::Point triangle[3];
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) triangle[c] = projected[static_cast<size_t>(faces(f, c))];
    const cv::Point* polygon = triangle;
    const int corners = 3;
    cv::fillPoly(drawn, &polygon, &corners, 1, cv::Scalar(1), cv::LINE_8, kSubPixelBits);
  }
  return drawn;
}

double silhouette_iou(const cv::Mat& sections, const Vertices& cam_verts, const Faces& faces, const Intrinsics& k) {
  const cv::Mat drawn = filled_silhouette(cam_verts, faces, k, sections.rows, sections.cols);
  const cv::Mat region = sections != kBackground;
  const int both = cv::countNonZero(region & drawn), either = cv::countNonZero(region | drawn);
  return either > 0 ? static_cast<double>(both) / either : 0.0;
}

double fit_quality(std::optional<double> residual_m, double fit_cap_m) {
  if (!residual_m || !std::isfinite(*residual_m) || fit_cap_m <= 0) return kUnrefinedFitQuality;
  return std::clamp(1.0 - *residual_m / fit_cap_m, 0.0, 1.0);
}

double agreement(const cv::Mat& sections, const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                 std::optional<double> residual_m, double fit_cap_m) {
  return silhouette_iou(sections, cam_verts, faces, k) * fit_quality(residual_m, fit_cap_m);
}

}  // namespace vrp
