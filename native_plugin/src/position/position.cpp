// The position-from-depth stage, held to python/vrprop/track/position.py: every step is the
// reference's float64 arithmetic in the reference's order (numpy's rounding, medians and pairwise
// sums included), so that the native tracker lands on the same position to ~1e-15 m.
#include "position/position.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace vrp {
namespace {

// Below this |det| a ray runs along the triangle's plane: no hit (the reference's threshold).
constexpr double kParallelDet = 1e-12;
// A vertex nearer than this (metres) counts as behind the camera: no silhouette to compare.
constexpr double kNearPlane = 1e-3;
// cv::fillPoly's fractional bits for the silhouette: quarter-pixel vertices, as the reference.
constexpr int kSubPixelBits = 2;
constexpr double kSubPixelScale = 1 << kSubPixelBits;
// The nearest 1/kFrontFraction of the vertices is the mesh's front (the first depth guess).
constexpr Eigen::Index kFrontFraction = 5;
// Sideways-then-along-the-ray corrections, as the reference.
constexpr int kCorrections = 2;
// Slack (normalised image units, ~0.6 px at fx 622) of the face/ray culling box: far above the
// rounding of the reference's barycentric test, so culling never drops a face it would hit.
constexpr double kCullMargin = 1e-3;
// Spare pixels around the silhouette's drawing box: fillPoly's outline and span rounding stay inside.
constexpr int kDrawMargin = 2;
// numpy's pairwise summation: blocks of this many are summed by 8 accumulators (PW_BLOCKSIZE).
constexpr std::size_t kPairwiseBlock = 128;
constexpr std::size_t kPairwiseUnroll = 8;

// ---- numpy's numerics -------------------------------------------------------------------------

// np.add.reduce of a contiguous float64 array (numpy's pairwise sum), so means match bit for bit.
double numpy_sum(const double* a, std::size_t n) {
  if (n < kPairwiseUnroll) {
    double sum = -0.0;
    for (std::size_t i = 0; i < n; ++i) sum += a[i];
    return sum;
  }
  if (n <= kPairwiseBlock) {
    double r[kPairwiseUnroll];
    for (std::size_t j = 0; j < kPairwiseUnroll; ++j) r[j] = a[j];
    std::size_t i = kPairwiseUnroll;
    for (; i < n - n % kPairwiseUnroll; i += kPairwiseUnroll)
      for (std::size_t j = 0; j < kPairwiseUnroll; ++j) r[j] += a[i + j];
    double sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) sum += a[i];
    return sum;
  }
  std::size_t half = n / 2;
  half -= half % kPairwiseUnroll;
  return numpy_sum(a, half) + numpy_sum(a + half, n - half);
}

// np.mean of a contiguous float64 array: the reduction starts from add's identity, 0.
double numpy_mean(const double* a, std::size_t n) { return (0.0 + numpy_sum(a, n)) / static_cast<double>(n); }

// np.median: the middle value, or the mean of the two middle ones computed in T (float32 stays float32).
template <typename T>
T numpy_median(std::vector<T> values) {
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const T upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const T lower = *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid));
  return (lower + upper) / T(2);
}

// np.round (half to even) under the default rounding mode.
double round_half_even(double x) { return std::nearbyint(x); }

// .astype(np.int32) of a rounded value; out of range (or NaN) gives INT32_MIN as numpy does on x86.
int32_t to_int32(double x) {
  constexpr double kLow = static_cast<double>(std::numeric_limits<int32_t>::min());
  constexpr double kHigh = static_cast<double>(std::numeric_limits<int32_t>::max());
  return (x >= kLow && x <= kHigh) ? static_cast<int32_t>(x) : std::numeric_limits<int32_t>::min();
}

// ---- geometry ---------------------------------------------------------------------------------

struct Vec3 {
  double x, y, z;
};

Vec3 row(const Vertices& v, Eigen::Index i) { return {v(i, 0), v(i, 1), v(i, 2)}; }
Vec3 minus(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
// np.cross's formula, component by component.
Vec3 cross(const Vec3& a, const Vec3& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
// (a * b).sum(-1): left to right.
double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

Vertices translated(const Vertices& verts, const Eigen::Vector3d& t) {
  Vertices moved(verts.rows(), 3);
  for (Eigen::Index i = 0; i < verts.rows(); ++i)
    for (int c = 0; c < 3; ++c) moved(i, c) = verts(i, c) + t(c);
  return moved;
}

// The camera ray through pixel (u, v), at unit depth.
Eigen::Vector3d pixel_ray(const Intrinsics& k, double u, double v) {
  return {(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0};
}

// ---- ray casting ------------------------------------------------------------------------------

// Moller-Trumbore quantities of one triangle that do not depend on the ray (origin at the camera).
struct Triangle {
  Vec3 s, e1, e2, q;  // s = origin - a, q = s x e1
  double e2q;         // e2 . q: the hit distance times det
};

Triangle make_triangle(const Vertices& verts, const Faces& faces, Eigen::Index f) {
  const Vec3 a = row(verts, faces(f, 0));
  Triangle tri;
  tri.e1 = minus(row(verts, faces(f, 1)), a);
  tri.e2 = minus(row(verts, faces(f, 2)), a);
  tri.s = {-a.x, -a.y, -a.z};
  tri.q = cross(tri.s, tri.e1);
  tri.e2q = dot(tri.e2, tri.q);
  return tri;
}

// Distance along `d` to the triangle, or +inf on a miss: the reference's test, operation for operation.
double hit_distance(const Vec3& d, const Triangle& tri) {
  constexpr double kMiss = std::numeric_limits<double>::infinity();
  const Vec3 p = cross(d, tri.e2);
  const double det = dot(tri.e1, p);
  if (!(std::abs(det) > kParallelDet)) return kMiss;
  const double inv = 1.0 / det;
  const double u = dot(tri.s, p) * inv;
  const double v = dot(d, tri.q) * inv;
  const double dist = tri.e2q * inv;
  return (u >= 0 && v >= 0 && u + v <= 1 && dist > 0) ? dist : kMiss;
}

// Axis-aligned box in normalised image coordinates (x/z, y/z).
struct ImageBox {
  double u0 = std::numeric_limits<double>::infinity(), v0 = u0;
  double u1 = -u0, v1 = -u0;
  void add(double u, double v) {
    u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
  }
  void widen(double by) { u0 -= by, v0 -= by, u1 += by, v1 += by; }
  bool contains(double u, double v) const { return u >= u0 && u <= u1 && v >= v0 && v <= v1; }
  bool overlaps(const ImageBox& o) const { return u0 <= o.u1 && o.u0 <= u1 && v0 <= o.v1 && o.v0 <= v1; }
};

// A ray's direction and where it pierces the image plane (valid only when it points forward).
struct Ray {
  Vec3 d;
  double u, v;
  bool forward;
};

std::vector<Ray> make_rays(const Vertices& directions) {
  std::vector<Ray> rays(directions.rows());
  for (Eigen::Index r = 0; r < directions.rows(); ++r) {
    const Vec3 d = row(directions, r);
    const double u = d.x / d.z, v = d.y / d.z;
    rays[r] = {d, u, v, d.z > 0 && std::isfinite(u) && std::isfinite(v)};
  }
  return rays;
}

// Normalised image coordinates of the vertices in front of the camera (NaN for the others).
std::vector<std::pair<double, double>> image_coordinates(const Vertices& verts) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<double, double>> uv(verts.rows());
  for (Eigen::Index i = 0; i < verts.rows(); ++i)
    uv[i] = verts(i, 2) > 0 ? std::make_pair(verts(i, 0) / verts(i, 2), verts(i, 1) / verts(i, 2))
                            : std::make_pair(kNaN, kNaN);
  return uv;
}

// The widened image box of a face wholly in front of the camera: a ray hitting the face pierces
// the image plane inside the box of its corners' projections. False when a corner is not in front.
bool face_box(const std::vector<std::pair<double, double>>& uv, const Faces& faces, Eigen::Index f, ImageBox& box) {
  box = ImageBox{};
  for (int c = 0; c < 3; ++c) {
    const auto& [u, v] = uv[faces(f, c)];
    if (!std::isfinite(u) || !std::isfinite(v)) return false;
    box.add(u, v);
  }
  box.widen(kCullMargin);
  return true;
}

}  // namespace

Eigen::VectorXd ray_mesh_depths(const Vertices& directions, const Vertices& cam_verts, const Faces& faces) {
  const std::vector<Ray> rays = make_rays(directions);
  ImageBox all_rays;  // where the forward rays pierce the image plane: most faces lie elsewhere
  bool any_backward = false;
  for (const Ray& ray : rays) {
    if (ray.forward) all_rays.add(ray.u, ray.v);
    any_backward = any_backward || !ray.forward;
  }

  const auto uv = image_coordinates(cam_verts);
  std::vector<double> nearest(rays.size(), std::numeric_limits<double>::infinity());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    ImageBox box;
    const bool cullable = face_box(uv, faces, f, box);
    if (cullable && !any_backward && !box.overlaps(all_rays)) continue;
    const Triangle tri = make_triangle(cam_verts, faces, f);
    for (std::size_t r = 0; r < rays.size(); ++r) {
      if (cullable && rays[r].forward && !box.contains(rays[r].u, rays[r].v)) continue;
      nearest[r] = std::min(nearest[r], hit_distance(rays[r].d, tri));
    }
  }

  Eigen::VectorXd depths(static_cast<Eigen::Index>(rays.size()));
  for (std::size_t r = 0; r < rays.size(); ++r)
    depths(static_cast<Eigen::Index>(r)) =
        std::isfinite(nearest[r]) ? nearest[r] * rays[r].d.z : std::numeric_limits<double>::quiet_NaN();
  return depths;
}

namespace {

// ---- silhouettes ------------------------------------------------------------------------------

// np.round(k.project(v) * 4).astype(np.int32): the vertices in quarter pixels.
std::vector<cv::Point> quarter_pixel_projection(const Vertices& cam_verts, const Intrinsics& k) {
  std::vector<cv::Point> points(cam_verts.rows());
  for (Eigen::Index i = 0; i < cam_verts.rows(); ++i) {
    const double u = k.fx * cam_verts(i, 0) / cam_verts(i, 2) + k.cx;
    const double v = k.fy * cam_verts(i, 1) / cam_verts(i, 2) + k.cy;
    points[i] = {to_int32(round_half_even(u * kSubPixelScale)), to_int32(round_half_even(v * kSubPixelScale))};
  }
  return points;
}

// The frame pixels the faces' drawing can touch (their corners' box, widened), clipped to the
// frame. Drawing into just this part of the frame gives the same pixels: the sides inside the
// frame are never reached, and the clipped sides are the frame's own borders.
cv::Rect drawing_box(const std::vector<cv::Point>& points, const Faces& faces, int rows, int cols) {
  if (faces.rows() == 0) return {};
  int64_t x0 = std::numeric_limits<int64_t>::max(), y0 = x0, x1 = std::numeric_limits<int64_t>::min(), y1 = x1;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const cv::Point& p = points[faces(f, c)];
      x0 = std::min<int64_t>(x0, p.x), y0 = std::min<int64_t>(y0, p.y);
      x1 = std::max<int64_t>(x1, p.x), y1 = std::max<int64_t>(y1, p.y);
    }
  // Quarter pixels to whole pixels (floor), then the margin, then the frame.
  const auto to_pixel = [](int64_t quarter) { return quarter >> kSubPixelBits; };
  const int64_t left = std::max<int64_t>(0, to_pixel(x0) - kDrawMargin);
  const int64_t top = std::max<int64_t>(0, to_pixel(y0) - kDrawMargin);
  const int64_t right = std::min<int64_t>(cols, to_pixel(x1) + 1 + kDrawMargin);
  const int64_t bottom = std::min<int64_t>(rows, to_pixel(y1) + 1 + kDrawMargin);
  if (left >= right || top >= bottom) return {};
  return {static_cast<int>(left), static_cast<int>(top), static_cast<int>(right - left), static_cast<int>(bottom - top)};
}

// All faces in one cv::fillPoly call, as the reference (one call matters: fillPoly fills the
// parity of all the edges together, not the union of the triangles). `canvas` is the frame's
// part at `box`; the points move by whole pixels, which fillPoly's fixed point carries exactly.
void fill_faces(cv::Mat& canvas, const cv::Rect& box, const std::vector<cv::Point>& points, const Faces& faces) {
  const auto n = static_cast<std::size_t>(faces.rows());
  std::vector<cv::Point> corners(3 * n);
  std::vector<const cv::Point*> polygons(n);
  const std::vector<int> corner_counts(n, 3);
  const cv::Point shift(box.x * (1 << kSubPixelBits), box.y * (1 << kSubPixelBits));
  for (std::size_t f = 0; f < n; ++f) {
    for (int c = 0; c < 3; ++c) corners[3 * f + c] = points[faces(static_cast<Eigen::Index>(f), c)] - shift;
    polygons[f] = &corners[3 * f];
  }
  cv::fillPoly(canvas, polygons.data(), corner_counts.data(), static_cast<int>(n), cv::Scalar(1), cv::LINE_8,
               kSubPixelBits);
}

}  // namespace

cv::Mat draw_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols) {
  cv::Mat frame = cv::Mat::zeros(rows, cols, CV_8U);
  const std::vector<cv::Point> points = quarter_pixel_projection(cam_verts, k);
  const cv::Rect box = drawing_box(points, faces, rows, cols);
  if (box.empty()) return frame;
  cv::Mat canvas = frame(box);
  fill_faces(canvas, box, points, faces);
  return frame;
}

std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   int rows, int cols) {
  if ((cam_verts.col(2).array() <= kNearPlane).any()) return std::nullopt;
  const std::vector<cv::Point> points = quarter_pixel_projection(cam_verts, k);
  const cv::Rect box = drawing_box(points, faces, rows, cols);
  if (box.empty()) return std::nullopt;
  cv::Mat canvas = cv::Mat::zeros(box.size(), CV_8U);
  fill_faces(canvas, box, points, faces);
  const cv::Moments m = cv::moments(canvas, /*binaryImage=*/true);
  if (!(m.m00 > 0)) return std::nullopt;
  return Eigen::Vector2d(m.m10 / m.m00 + box.x, m.m01 / m.m00 + box.y);
}

namespace {

// ---- position ---------------------------------------------------------------------------------

// Segmented pixels with depth, in np.nonzero's (row-major) order.
struct DepthSamples {
  std::vector<int> xs, ys;
  std::vector<float> z;
  std::size_t size() const { return z.size(); }
};

void collect_samples(const cv::Mat& mask, const cv::Mat& depth, const cv::Rect& region, DepthSamples& out) {
  for (int y = region.y; y < region.y + region.height; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const float* d = depth.ptr<float>(y);
    for (int x = region.x; x < region.x + region.width; ++x)
      if (m[x] != 0 && d[x] > 0) out.xs.push_back(x), out.ys.push_back(y), out.z.push_back(d[x]);
  }
}

// The square of half-side `window` around the rounded centroid, clipped to the frame (the
// reference's slice; a centroid that far off the frame, which a segmentation never gives, would
// make numpy's negative slice ends wrap instead).
cv::Rect centroid_window(const Eigen::Vector2d& centroid, int window, int rows, int cols) {
  const auto centre_u = static_cast<int64_t>(round_half_even(centroid.x()));
  const auto centre_v = static_cast<int64_t>(round_half_even(centroid.y()));
  const auto clip = [](int64_t x, int64_t size) { return std::clamp<int64_t>(x, 0, size); };
  const int64_t left = clip(centre_u - window, cols), right = clip(centre_u + window + 1, cols);
  const int64_t top = clip(centre_v - window, rows), bottom = clip(centre_v + window + 1, rows);
  if (left >= right || top >= bottom) return {};
  return {static_cast<int>(left), static_cast<int>(top), static_cast<int>(right - left), static_cast<int>(bottom - top)};
}

// The window's samples, or the whole mask's when the window has too few.
DepthSamples sample_depths(const cv::Mat& mask, const cv::Mat& depth, const Eigen::Vector2d& centroid,
                           const PositionOptions& options) {
  DepthSamples samples;
  collect_samples(mask, depth, centroid_window(centroid, options.window, mask.rows, mask.cols), samples);
  if (samples.size() < static_cast<std::size_t>(options.min_samples)) {
    samples = DepthSamples{};
    collect_samples(mask, depth, cv::Rect(0, 0, mask.cols, mask.rows), samples);
  }
  return samples;
}

// Mean depth of the nearest fifth of the vertices (at least one), summed in ascending order as numpy does.
double front_depth(const Vertices& verts) {
  std::vector<double> z(static_cast<std::size_t>(verts.rows()));
  for (Eigen::Index i = 0; i < verts.rows(); ++i) z[i] = verts(i, 2);
  const auto nearest = static_cast<std::size_t>(std::max<Eigen::Index>(1, verts.rows() / kFrontFraction));
  std::partial_sort(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(nearest), z.end());
  return numpy_mean(z.data(), nearest);
}

// np.linspace(0, n - 1, m).round().astype(int): m evenly spread sample indices.
std::vector<std::size_t> spread_picks(std::size_t n, std::size_t m) {
  std::vector<std::size_t> picks(m, 0);
  if (m < 2) return picks;
  const double step = static_cast<double>(n - 1) / static_cast<double>(m - 1);
  for (std::size_t i = 0; i + 1 < m; ++i)
    picks[i] = static_cast<std::size_t>(round_half_even(static_cast<double>(i) * step));
  picks[m - 1] = n - 1;
  return picks;
}

// The picked samples' rays and measured depths.
struct RaySamples {
  Vertices directions;
  std::vector<float> z;
};

RaySamples pick_rays(const DepthSamples& samples, const Intrinsics& k, int max_rays) {
  const std::vector<std::size_t> picks =
      spread_picks(samples.size(), std::min(static_cast<std::size_t>(std::max(0, max_rays)), samples.size()));
  RaySamples rays{Vertices(static_cast<Eigen::Index>(picks.size()), 3), {}};
  rays.z.reserve(picks.size());
  for (std::size_t i = 0; i < picks.size(); ++i) {
    const std::size_t s = picks[i];
    rays.directions.row(static_cast<Eigen::Index>(i)) = pixel_ray(k, samples.xs[s], samples.ys[s]).transpose();
    rays.z.push_back(samples.z[s]);
  }
  return rays;
}

// Moves the mesh sideways (at its depth) until its silhouette's centroid is the segmented pixels'.
Eigen::Vector3d centre_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows,
                                  int cols, const Eigen::Vector2d& centroid, const Eigen::Vector3d& t) {
  const auto drawn = silhouette_centroid(translated(cam_verts, t), faces, k, rows, cols);
  if (!drawn) return t;
  const Eigen::Vector3d shift((centroid.x() - drawn->x()) / k.fx, (centroid.y() - drawn->y()) / k.fy, 0.0);
  return t + shift * t.z();
}

// Moves the mesh along its ray by the median difference of measured and cast depths (unchanged
// with too few hits).
Eigen::Vector3d match_cast_depths(const Vertices& cam_verts, const Faces& faces, const RaySamples& rays,
                                  int min_samples, const Eigen::Vector3d& t) {
  const Eigen::VectorXd cast = ray_mesh_depths(rays.directions, translated(cam_verts, t), faces);
  std::vector<double> differences;
  for (Eigen::Index r = 0; r < cast.size(); ++r)
    if (std::isfinite(cast(r))) differences.push_back(static_cast<double>(rays.z[r]) - cast(r));
  if (differences.size() < static_cast<std::size_t>(min_samples)) return t;
  const double scale = 1 + numpy_median(differences) / t.z();
  return t * scale;
}

}  // namespace

std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options) {
  const DepthSamples samples = sample_depths(mask, depth, centroid, options);
  if (samples.size() == 0 || samples.size() < static_cast<std::size_t>(options.min_samples) || cam_verts.rows() == 0)
    return std::nullopt;

  // First guess: the origin on the centroid's ray, the mesh's front at the median measured depth.
  const double measured = static_cast<double>(numpy_median(samples.z));
  Eigen::Vector3d t = pixel_ray(k, centroid.x(), centroid.y()) * (measured - front_depth(cam_verts));

  const RaySamples rays = pick_rays(samples, k, options.max_rays);
  for (int i = 0; i < kCorrections; ++i) {
    t = centre_silhouette(cam_verts, faces, k, mask.rows, mask.cols, centroid, t);
    t = match_cast_depths(cam_verts, faces, rays, options.min_samples, t);
    if (t.z() <= options.min_depth) return std::nullopt;  // cast depths far behind the measured ones
  }
  return t;
}

}  // namespace vrp
