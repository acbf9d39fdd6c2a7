#include "agreement/agreement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include <opencv2/imgproc.hpp>

#include "core/errors.hpp"
#include "region/region.hpp"

namespace vrp {
namespace {

constexpr double kNearPlane = 1e-3;  // metres: nearer vertices project nowhere sensible
constexpr int kSubPixelBits = 2;     // quarter pixels, as the reference draws
constexpr double kSubPixelScale = 1 << kSubPixelBits;

// `box` (holding every drawn pixel) grown by near_px and clipped to the frame: every pixel the
// overlap, the labels and the surroundings count lies in it, so they are counted there alone (the
// same counts as over the frame).
cv::Rect grown_box(const cv::Rect& box, int near_px, const cv::Size& frame) {
  if (box.empty()) return {};
  const cv::Rect grown(box.x - near_px, box.y - near_px, box.width + 2 * near_px, box.height + 2 * near_px);
  return grown & cv::Rect(cv::Point(0, 0), frame);
}

// `within`, or (without one) the whole frame.
cv::Rect box_or_frame(const cv::Rect* within, const cv::Size& frame) {
  return within != nullptr ? (*within & cv::Rect(cv::Point(0, 0), frame)) : cv::Rect(cv::Point(0, 0), frame);
}

// The mesh drawn far to near (python: rendered_faces): per pixel of `box` the index of the face
// shown there (CV_32S, -1 where none), and each face's mean depth. One fill of the faces gives both
// the sections and the depth; drawn in the box around the projected vertices only, so that nothing
// is filled or cleared across the rest of the frame (the same pixels as drawing on the whole frame:
// the box moves the quarter-pixel corners by whole pixels).
struct FaceDrawing {
  cv::Rect box;
  cv::Mat face;
  std::vector<double> mean_z;
};

FaceDrawing draw_faces(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols) {
  FaceDrawing out;
  if (cam_verts.rows() == 0 || (cam_verts.col(2).array() <= kNearPlane).any()) return out;
  std::vector<cv::Point> projected(static_cast<size_t>(cam_verts.rows()));
  for (Eigen::Index i = 0; i < cam_verts.rows(); ++i)  // np.round (half to even) of quarter pixels
    projected[static_cast<size_t>(i)] = {
        static_cast<int>(std::nearbyint((k.fx * cam_verts(i, 0) / cam_verts(i, 2) + k.cx) * kSubPixelScale)),
        static_cast<int>(std::nearbyint((k.fy * cam_verts(i, 1) / cam_verts(i, 2) + k.cy) * kSubPixelScale))};
  const cv::Rect corners = cv::boundingRect(projected);  // quarter pixels
  const int margin = 1;                                  // pixels: a polygon's edge pixels lie within its corners' pixels
  const int u0 = std::max(0, (corners.x >> kSubPixelBits) - margin), v0 = std::max(0, (corners.y >> kSubPixelBits) - margin);
  const int u1 = std::min(cols, ((corners.x + corners.width) >> kSubPixelBits) + margin + 1);
  const int v1 = std::min(rows, ((corners.y + corners.height) >> kSubPixelBits) + margin + 1);
  if (u1 <= u0 || v1 <= v0) return out;
  out.box = cv::Rect(u0, v0, u1 - u0, v1 - v0);
  out.face = cv::Mat(out.box.size(), CV_32S, cv::Scalar(-1));
  const cv::Point shift(u0 << kSubPixelBits, v0 << kSubPixelBits);
  for (cv::Point& p : projected) p -= shift;
  out.mean_z.resize(static_cast<size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    out.mean_z[static_cast<size_t>(f)] = (cam_verts(faces(f, 0), 2) + cam_verts(faces(f, 1), 2) + cam_verts(faces(f, 2), 2)) / 3;
  std::vector<size_t> far_to_near(out.mean_z.size());
  std::iota(far_to_near.begin(), far_to_near.end(), size_t{0});
  std::stable_sort(far_to_near.begin(), far_to_near.end(), [&](size_t a, size_t b) { return out.mean_z[a] > out.mean_z[b]; });
  cv::Point triangle[3];
  const cv::Point* polygon = triangle;
  const int three = 3;
  for (size_t f : far_to_near) {
    for (int c = 0; c < 3; ++c) triangle[c] = projected[static_cast<size_t>(faces(static_cast<Eigen::Index>(f), c))];
    cv::fillPoly(out.face, &polygon, &three, 1, cv::Scalar(static_cast<double>(f)), cv::LINE_8, kSubPixelBits);
  }
  return out;
}

}  // namespace

std::vector<uint8_t> face_sections_of(const PropModel& model) {
  std::vector<uint8_t> out(static_cast<size_t>(model.faces.rows()));
  for (Eigen::Index f = 0; f < model.faces.rows(); ++f)
    out[static_cast<size_t>(f)] = static_cast<uint8_t>(model.vertex_sections[static_cast<size_t>(model.faces(f, 0))]);
  return out;
}

cv::Mat rendered_sections(const Vertices& cam_verts, const Faces& faces, const std::vector<uint8_t>& face_sections,
                          const Intrinsics& k, int rows, int cols, cv::Mat* drawn_depth, cv::Rect* drawn_box) {
  cv::Mat drawn(rows, cols, CV_8U, cv::Scalar(kBackground));
  if (drawn_depth != nullptr) *drawn_depth = cv::Mat(rows, cols, CV_32F, cv::Scalar(0));
  const FaceDrawing drawing = draw_faces(cam_verts, faces, k, rows, cols);
  if (drawn_box != nullptr) *drawn_box = drawing.face.empty() ? cv::Rect() : drawing.box;
  if (drawing.face.empty()) return drawn;
  for (int v = 0; v < drawing.box.height; ++v) {
    const int32_t* face = drawing.face.ptr<int32_t>(v);
    uint8_t* section = drawn.ptr<uint8_t>(drawing.box.y + v) + drawing.box.x;
    float* z = drawn_depth != nullptr ? drawn_depth->ptr<float>(drawing.box.y + v) + drawing.box.x : nullptr;
    for (int u = 0; u < drawing.box.width; ++u) {
      if (face[u] < 0) continue;
      section[u] = face_sections[static_cast<size_t>(face[u])];
      if (z != nullptr) z[u] = static_cast<float>(drawing.mean_z[static_cast<size_t>(face[u])]);
    }
  }
  return drawn;
}

namespace {

// The silhouette's pixels outside the region (CV_8U mask) whose measured depth `compared` says the
// prop is not seen there: compared(measured, mesh_z) for each such pixel with a depth reading.
template <typename Compare>
cv::Mat silhouette_outside_region_where(const cv::Mat& sections, const cv::Mat& drawn, const cv::Mat& drawn_depth,
                                        const cv::Mat& depth, const cv::Rect* within, const char* what, Compare compared) {
  if (sections.type() != CV_8UC1 || drawn.type() != CV_8UC1 || drawn_depth.type() != CV_32FC1 || depth.type() != CV_32FC1 ||
      drawn.size() != sections.size() || drawn_depth.size() != sections.size() || depth.size() != sections.size())
    throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string("agreement: ") + what +
                                                " needs CV_8U sections and drawn, CV_32F depths, all of one size");
  cv::Mat out(sections.size(), CV_8U, cv::Scalar(0));
  const cv::Rect box = box_or_frame(within, sections.size());
  for (int v = box.y; v < box.y + box.height; ++v) {
    const uint8_t* region = sections.ptr<uint8_t>(v);
    const uint8_t* shown = drawn.ptr<uint8_t>(v);
    const float* mesh_z = drawn_depth.ptr<float>(v);
    const float* measured = depth.ptr<float>(v);
    uint8_t* row = out.ptr<uint8_t>(v);
    const int end = box.x + box.width;
    for (int u = box.x; u < end; ++u) {
      if (u + kBackgroundRun <= end && all_background(shown + u)) {
        u += kBackgroundRun - 1;
        continue;
      }
      row[u] = shown[u] != kBackground && region[u] == kBackground && measured[u] > 0 && compared(measured[u], mesh_z[u]) ? 255 : 0;
    }
  }
  return out;
}

}  // namespace

cv::Mat hidden(const cv::Mat& sections, const cv::Mat& drawn, const cv::Mat& drawn_depth, const cv::Mat& depth, double margin_m,
               const cv::Rect* within) {
  const float margin = static_cast<float>(margin_m);  // compared in float32, as numpy does
  return silhouette_outside_region_where(sections, drawn, drawn_depth, depth, within, "hidden",
                                         [margin](float measured, float mesh_z) { return measured < mesh_z - margin; });
}

cv::Mat seen_through(const cv::Mat& sections, const cv::Mat& drawn, const cv::Mat& drawn_depth, const cv::Mat& depth,
                     double margin_m, const cv::Rect* within) {
  const float margin = static_cast<float>(margin_m);
  return silhouette_outside_region_where(sections, drawn, drawn_depth, depth, within, "seen_through",
                                         [margin](float measured, float mesh_z) { return measured > mesh_z + margin; });
}

std::pair<double, double> overlap_and_labels(const cv::Mat& sections, const cv::Mat& drawn, int near_px, const cv::Mat* hidden_px,
                                             const cv::Mat* seen_through_px, const cv::Rect* within) {
  const cv::Rect drawn_in = within != nullptr ? box_or_frame(within, drawn.size()) : cv::boundingRect(drawn != kBackground);
  const cv::Rect box = grown_box(drawn_in, near_px, drawn.size());
  if (box.empty()) return {0.0, 0.0};
  const cv::Mat region = sections(box) != kBackground, silhouette = drawn(box) != kBackground;
  const cv::Mat both = region & silhouette;
  const int shared = cv::countNonZero(both);
  if (shared == 0) return {0.0, 0.0};
  const cv::Mat near = near_silhouette(drawn(box), near_px);
  const cv::Mat seen = hidden_px == nullptr ? silhouette : silhouette & ~(*hidden_px)(box);
  int counted = cv::countNonZero(seen | (region & near));
  if (seen_through_px != nullptr)  // already counted once among the seen pixels
    counted += (kSeenThroughWeight - 1) * cv::countNonZero((*seen_through_px)(box));
  const int same = cv::countNonZero(both & (sections(box) == drawn(box)));
  return {static_cast<double>(shared) / counted, static_cast<double>(same) / shared};
}

double fit_quality(std::optional<double> residual_m, double fit_cap_m) {
  if (!residual_m || !std::isfinite(*residual_m) || fit_cap_m <= 0) return kUnrefinedFitQuality;
  return std::clamp(1.0 - *residual_m / fit_cap_m, 0.0, 1.0);
}

cv::Mat near_silhouette(const cv::Mat& drawn, int near_px, const cv::Rect* within) {
  const cv::Mat kernel = cv::Mat::ones(2 * near_px + 1, 2 * near_px + 1, CV_8U);
  cv::Mat near;
  if (within == nullptr) {
    cv::dilate(drawn != kBackground, near, kernel);
    return near;
  }
  near = cv::Mat::zeros(drawn.size(), CV_8U);
  const cv::Rect box = grown_box(box_or_frame(within, drawn.size()), near_px, drawn.size());
  if (box.empty()) return near;
  cv::Mat local = near(box);
  cv::dilate(drawn(box) != kBackground, local, kernel);  // every drawn pixel within: nothing beyond the box to dilate
  return near;
}

double agreement(const cv::Mat& sections, const cv::Mat& drawn, std::optional<double> residual_m, double fit_cap_m,
                 const cv::Mat* hidden_px, const cv::Mat* seen_through_px, const cv::Rect* within) {
  const auto [overlap, labels] = overlap_and_labels(sections, drawn, kNearPx, hidden_px, seen_through_px, within);
  return overlap * labels * fit_quality(residual_m, fit_cap_m);
}

}  // namespace vrp
