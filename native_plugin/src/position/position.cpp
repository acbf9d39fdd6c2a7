// The position-from-depth stage, held to python/vrprop/track/position.py: every step is the
// reference's float64 arithmetic in the reference's order (numpy's rounding, medians and pairwise
// sums included; cv2.fillPoly's and cv2.moments' integer arithmetic rebuilt), so that given the
// same inputs the native tracker lands on the same position to the bit.
#include "position/position.hpp"

#include <algorithm>
#include <array>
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
// Spare pixels around the silhouette's drawing box (outlines and spans stay within the corners' box).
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

// np.round (half to even), as std::nearbyint in the default rounding mode (the sign of a zero
// aside) but inline: below 2^52, adding and taking away 2^52 leaves the nearest integer, ties to
// even; from 2^52 on, x is whole.
double round_half_even(double x) {
  constexpr double kWhole = 4503599627370496.0;  // 2^52: from here on every double is an integer
  if (!(std::abs(x) < kWhole)) return x;
  return x >= 0 ? (x + kWhole) - kWhole : std::copysign((x - kWhole) + kWhole, x);
}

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
  // Forward rays by where they pierce the image plane (v, then u): a face tests only the rays
  // inside its box. Other rays (none in the position stage) are tested against every face.
  std::vector<std::size_t> by_v, others;
  for (std::size_t r = 0; r < rays.size(); ++r) (rays[r].forward ? by_v : others).push_back(r);
  std::sort(by_v.begin(), by_v.end(), [&](std::size_t a, std::size_t b) { return rays[a].v < rays[b].v; });
  ImageBox all_rays;  // most faces lie outside it: one test drops them
  for (const std::size_t r : by_v) all_rays.add(rays[r].u, rays[r].v);
  std::vector<double> sorted_v(by_v.size());
  for (std::size_t i = 0; i < by_v.size(); ++i) sorted_v[i] = rays[by_v[i]].v;

  const auto uv = image_coordinates(cam_verts);
  std::vector<double> nearest(rays.size(), std::numeric_limits<double>::infinity());
  const auto test = [&](std::size_t r, const Triangle& tri) {
    nearest[r] = std::min(nearest[r], hit_distance(rays[r].d, tri));
  };
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    ImageBox box;
    const bool cullable = face_box(uv, faces, f, box);
    if (cullable && others.empty() && !box.overlaps(all_rays)) continue;
    const auto first = cullable ? std::lower_bound(sorted_v.begin(), sorted_v.end(), box.v0) : sorted_v.begin();
    const auto last = cullable ? std::upper_bound(first, sorted_v.end(), box.v1) : sorted_v.end();
    if (first == last && others.empty()) continue;
    const Triangle tri = make_triangle(cam_verts, faces, f);
    for (auto it = first; it != last; ++it) {
      const std::size_t r = by_v[static_cast<std::size_t>(it - sorted_v.begin())];
      if (!cullable || box.contains(rays[r].u, rays[r].v)) test(r, tri);
    }
    for (const std::size_t r : others) test(r, tri);
  }

  Eigen::VectorXd depths(static_cast<Eigen::Index>(rays.size()));
  for (std::size_t r = 0; r < rays.size(); ++r)
    depths(static_cast<Eigen::Index>(r)) =
        std::isfinite(nearest[r]) ? nearest[r] * rays[r].d.z : std::numeric_limits<double>::quiet_NaN();
  return depths;
}

namespace {

// ---- silhouettes: the reference's cv2.fillPoly and cv2.moments, pixel for pixel -------------
//
// One cv2.fillPoly call over all faces draws every polygon edge as an 8-connected line and fills
// the parity of all edges together (overlapping faces cancel: for a closed mesh it is mostly the
// wireframe). It is rebuilt here rather than called: OpenCV's scan keeps its edge list sorted by
// bubble sort, which the crossing edges of a wireframe make quadratic (5 ms for 3.6k faces), and
// OpenCV versions differ in clipping at the frame's border (the reference's 4.12 is followed).

// fillPoly's fixed point: 16 fractional bits (XY_SHIFT).
constexpr int kFixedBits = 16;

constexpr int64_t kFixedFraction = (int64_t{1} << kFixedBits) - 1;
// cv::moments sums binary images in tiles of this side, from the frame's corner (TILE_SIZE).
constexpr int kMomentTile = 32;
// cv::moments counts a binary pixel as 255 and scales its tile sums back by 1/255.
constexpr int kBinaryPixel = 255;

struct Point64 {
  int64_t x, y;
};

// Part of the frame being drawn into: pixels outside it stay 0 by construction of `box`.
struct Canvas {
  cv::Mat pixels;  // CV_8U, box.size(), a view into the frame or a buffer of its own
  cv::Rect box;    // where it lies in the frame
  int frame_cols, frame_rows;
  bool clips;      // some outline leaves the frame (else nothing needs clipping)
  bool contains(int64_t x, int64_t y) const {
    return x >= box.x && y >= box.y && x < box.x + box.width && y < box.y + box.height;
  }
  uint8_t* at(int64_t x, int64_t y) { return pixels.ptr<uint8_t>(int(y - box.y)) + (x - box.x); }
};

// cv::clipLine(Size, pt1, pt2) in OpenCV 4.12: Cohen-Sutherland against the frame, in place
// (also where it then reports the line outside, as callers use the moved ends).
bool clip_line(int64_t cols, int64_t rows, Point64& p1, Point64& p2) {
  if (cols <= 0 || rows <= 0) return false;
  const int64_t right = cols - 1, bottom = rows - 1;
  const auto outcode = [&](const Point64& p) {
    return (p.x < 0) + (p.x > right) * 2 + (p.y < 0) * 4 + (p.y > bottom) * 8;
  };
  const auto shift = [](int64_t a, int64_t b, int64_t num, int64_t den) {  // (int64)((double)a * b / den)
    return static_cast<int64_t>(static_cast<double>(a) * static_cast<double>(num - b) / static_cast<double>(den));
  };
  int c1 = outcode(p1), c2 = outcode(p2);
  if ((c1 & c2) == 0 && (c1 | c2) != 0) {
    if (c1 & 12) {
      const int64_t a = c1 < 8 ? 0 : bottom;
      p1.x += shift(a - p1.y, p1.x, p2.x, p2.y - p1.y);
      p1.y = a;
      c1 = (p1.x < 0) + (p1.x > right) * 2;
    }
    if (c2 & 12) {
      const int64_t a = c2 < 8 ? 0 : bottom;
      p2.x += shift(a - p2.y, p1.x, p2.x, p2.y - p1.y);
      p2.y = a;
      c2 = (p2.x < 0) + (p2.x > right) * 2;
    }
    if ((c1 & c2) == 0 && (c1 | c2) != 0) {
      if (c1) {
        const int64_t a = c1 == 1 ? 0 : right;
        p1.y += shift(a - p1.x, p1.y, p2.y, p2.x - p1.x);
        p1.x = a;
        c1 = 0;
      }
      if (c2) {
        const int64_t a = c2 == 1 ? 0 : right;
        p2.y += shift(a - p2.x, p1.y, p2.y, p2.x - p1.x);
        p2.x = a;
        c2 = 0;
      }
    }
  }
  return (c1 | c2) == 0;
}

// cv::line's 8-connected Bresenham (LineIterator, left to right), clipped to the frame.
void draw_line(Point64 a, Point64 b, Canvas& canvas) {
  if (canvas.clips) {
    const bool inside = a.x >= 0 && b.x >= 0 && a.y >= 0 && b.y >= 0 && a.x < canvas.frame_cols &&
                        b.x < canvas.frame_cols && a.y < canvas.frame_rows && b.y < canvas.frame_rows;
    if (!inside && !clip_line(canvas.frame_cols, canvas.frame_rows, a, b)) return;
  }
  // The canvas holds every drawable pixel (see drawing_area); a line's pixels lie between its ends.
  if (!canvas.contains(a.x, a.y) || !canvas.contains(b.x, b.y)) return;
  int64_t dx = b.x - a.x, dy = b.y - a.y;
  if (dx < 0) dx = -dx, dy = -dy, a = b;
  const auto row_step = static_cast<std::ptrdiff_t>(canvas.pixels.step[0]) * (dy < 0 ? -1 : 1);
  dy = dy < 0 ? -dy : dy;
  const bool steep = dy > dx;
  if (steep) std::swap(dx, dy);
  const std::ptrdiff_t major = steep ? row_step : 1, minor = steep ? 1 : row_step;
  uint8_t* pixel = canvas.at(a.x, a.y);
  for (int64_t i = 0, err = dx - 2 * dy; i <= dx; ++i) {
    *pixel = 1;
    const bool minor_step = err < 0;
    err += -2 * dy + (minor_step ? 2 * dx : 0);
    pixel += major + (minor_step ? minor : 0);
  }
}

// A polygon edge as fillPoly scans it: rows [y0, y1), fixed-point x at row y0 and per row.
struct ScanEdge {
  int64_t y0, y1, x, dx;
  bool flips;  // counts for the fill's parity (false: an edge shared by an even number of faces)
};

// a / b rounded toward zero, as C++ does, in 32 bits where both fit (several times faster).
int64_t truncating_divide(int64_t a, int64_t b) {
  constexpr int64_t kLow = std::numeric_limits<int32_t>::min(), kHigh = std::numeric_limits<int32_t>::max();
  const bool narrow = a > kLow && a <= kHigh && b > kLow && b <= kHigh;  // -INT32_MIN / -1 excluded
  return narrow ? static_cast<int32_t>(a) / static_cast<int32_t>(b) : a / b;
}

// fillPoly's CollectPolyEdges for one polygon edge (ends at their outline pixels): draws it and
// adds it to the scan unless horizontal, its x taken at whole pixels of the (clipped) outline.
void add_edge(const cv::Point& from, const cv::Point& to, bool flips, Canvas& canvas, std::vector<ScanEdge>& edges) {
  Point64 t0{from.x, from.y}, t1{to.x, to.y};
  draw_line(t0, t1, canvas);
  const int64_t y0 = t0.y, y1 = t1.y;  // the scan's rows: unclipped
  if (y0 == y1) return;
  if (!flips && std::abs(y1 - y0) < 2) return;  // nothing for the fill to mark (see fill_parity)
  const auto outside = [&](const Point64& t) {
    return t.x < 0 || t.y < 0 || t.x >= canvas.frame_cols || t.y >= canvas.frame_rows;
  };
  if (canvas.clips && (outside(t0) || outside(t1))) {
    Point64 c0 = t0, c1 = t1;
    clip_line(canvas.frame_cols, canvas.frame_rows, c0, c1);
    t0.x = c0.x, t1.x = c1.x;
    if (c0.y != c1.y) t0.y = c0.y, t1.y = c1.y;
  }
  const int64_t x0 = t0.x * (int64_t{1} << kFixedBits), x1 = t1.x * (int64_t{1} << kFixedBits);
  const int64_t dx = truncating_divide(x1 - x0, t1.y - t0.y);
  edges.push_back(y0 < y1 ? ScanEdge{y0, y1, x0 + (y0 - t0.y) * dx, dx, flips}
                          : ScanEdge{y1, y0, x1 + (y1 - t1.y) * dx, dx, flips});
}

// Rows between an edge's whole-pixel crossings: k * dx is whole (a multiple of 2^16) for k a
// multiple of 2^(16 - the trailing zero bits of dx).
int64_t whole_pixel_period(int64_t dx) {
  const auto fraction = static_cast<unsigned>(static_cast<uint64_t>(dx) & static_cast<uint64_t>(kFixedFraction));
  return fraction == 0 ? 1 : int64_t{1} << (kFixedBits - __builtin_ctz(fraction));
}

// fillPoly's FillEdgeCollection: on each row it fills between the 1st and 2nd, 3rd and 4th, ...
// edges in x order, ends included. That is: a pixel is filled where an odd number of edges lie
// left of it, or an edge lies exactly on it, which needs no sorting. An edge that does not flip
// only marks the pixels it lies exactly on; on its first row that is its outline's end, drawn
// already (add_edge drops such edges of one row). (OpenCV skips fewer than 2 edges: polygons
// never give exactly 1.)
void fill_parity(const std::vector<ScanEdge>& edges, Canvas& canvas) {
  constexpr uint8_t kToggle = 1, kOnEdge = 2;  // per pixel: an edge's parity starts here / an edge lies on it
  const int w = canvas.box.width, h = canvas.box.height;
  std::vector<uint8_t> marks(static_cast<std::size_t>(w) * h, 0), row_start(h, 0);
  const auto mark_on_edge = [&](int64_t x, int64_t y) {
    const int64_t column = (x >> kFixedBits) - canvas.box.x, row = y - canvas.box.y;
    if ((x & kFixedFraction) == 0 && column >= 0 && column < w && row >= 0 && row < h)
      marks[static_cast<std::size_t>(row * w + column)] |= kOnEdge;
  };
  for (const ScanEdge& e : edges) {
    if (!e.flips) {
      // It starts on a whole pixel (an edge inside the frame) and is on one again every period rows.
      const int64_t period = whole_pixel_period(e.dx);
      for (int64_t y = e.y0 + period; y < e.y1; y += period) mark_on_edge(e.x + (y - e.y0) * e.dx, y);
      continue;
    }
    const int64_t top = std::max<int64_t>(e.y0, canvas.box.y), bottom = std::min<int64_t>(e.y1, canvas.box.y + h);
    int64_t x = e.x + (top - e.y0) * e.dx;
    for (int64_t y = top; y < bottom; ++y, x += e.dx) {
      const int64_t right_of = (x >> kFixedBits) + 1 - canvas.box.x;  // the first column it lies left of
      if (right_of <= 0) {
        row_start[static_cast<std::size_t>(y - canvas.box.y)] ^= kToggle;
      } else if (right_of < w) {
        marks[static_cast<std::size_t>((y - canvas.box.y) * w + right_of)] ^= kToggle;
      }
      mark_on_edge(x, y);
    }
  }
  for (int r = 0; r < h; ++r) {
    uint8_t* out = canvas.pixels.ptr<uint8_t>(r);
    const uint8_t* mark = &marks[static_cast<std::size_t>(r) * w];
    uint8_t odd = row_start[r];
    for (int c = 0; c < w; ++c) {
      odd ^= mark[c] & kToggle;
      out[c] |= static_cast<uint8_t>(odd | (mark[c] >> 1));
    }
  }
}

// The pixels fillPoly's outlines run between: np.round(k.project(v) * 4).astype(np.int32) in
// quarter pixels (shift 2), rounded to whole pixels as fillPoly does, (q + 2) >> 2.
std::vector<cv::Point> outline_pixels(const Vertices& cam_verts, const Intrinsics& k) {
  const auto to_pixel = [](double quarter_pixel) {
    const int64_t quarter = to_int32(round_half_even(quarter_pixel * kSubPixelScale));
    return static_cast<int>((quarter + ((1 << kSubPixelBits) >> 1)) >> kSubPixelBits);
  };
  std::vector<cv::Point> pixels(cam_verts.rows());
  for (Eigen::Index i = 0; i < cam_verts.rows(); ++i)
    pixels[i] = {to_pixel(k.fx * cam_verts(i, 0) / cam_verts(i, 2) + k.cx),
                 to_pixel(k.fy * cam_verts(i, 1) / cam_verts(i, 2) + k.cy)};
  return pixels;
}

// The part of the frame the drawing can touch: the faces' corners' box (whole pixels, widened)
// when it lies inside the frame, else the whole frame (clipped edges are then scanned as OpenCV does).
struct DrawingArea {
  cv::Rect box;
  bool inside_frame;  // nothing to clip: edges may be drawn once whichever way they run
};

DrawingArea drawing_area(const std::vector<cv::Point>& pixels, const Faces& faces, int rows, int cols) {
  int64_t x0 = std::numeric_limits<int64_t>::max(), y0 = x0, x1 = std::numeric_limits<int64_t>::min(), y1 = x1;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const cv::Point& p = pixels[faces(f, c)];
      x0 = std::min<int64_t>(x0, p.x), y0 = std::min<int64_t>(y0, p.y);
      x1 = std::max<int64_t>(x1, p.x), y1 = std::max<int64_t>(y1, p.y);
    }
  x0 -= kDrawMargin, y0 -= kDrawMargin, x1 += kDrawMargin, y1 += kDrawMargin;
  if (x0 >= 0 && y0 >= 0 && x1 < cols && y1 < rows)
    return {{static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0 + 1), static_cast<int>(y1 - y0 + 1)},
            true};
  return {{0, 0, cols, rows}, false};
}

// All faces as the reference's single cv2.fillPoly call (value 1, LINE_8, shift 2), face by face.
void fill_faces(const std::vector<cv::Point>& points, const Faces& faces, Canvas& canvas) {
  std::vector<ScanEdge> edges;
  edges.reserve(3 * static_cast<std::size_t>(faces.rows()));
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const cv::Point &a = points[faces(f, 0)], &b = points[faces(f, 1)], &c = points[faces(f, 2)];
    add_edge(c, a, true, canvas, edges), add_edge(a, b, true, canvas, edges), add_edge(b, c, true, canvas, edges);
  }
  fill_parity(edges, canvas);
}

// The same drawing edge by edge: inside the frame an edge draws the same pixels and scan edge
// whichever way it runs, so a shared edge is drawn once and its even crossings cancel.
void fill_mesh_edges(const std::vector<cv::Point>& points, const MeshEdges& mesh, Canvas& canvas) {
  std::vector<ScanEdge> edges;
  edges.reserve(mesh.ends.size());
  for (std::size_t e = 0; e < mesh.ends.size(); ++e)
    add_edge(points[mesh.ends[e][0]], points[mesh.ends[e][1]], mesh.odd[e], canvas, edges);
  fill_parity(edges, canvas);
}

// The reference's drawing: edge by edge when nothing is clipped, else face by face as OpenCV.
void draw_faces(const std::vector<cv::Point>& points, const Faces& faces, const MeshEdges& edges, Canvas& canvas) {
  if (!canvas.clips) {
    fill_mesh_edges(points, edges, canvas);
  } else {
    fill_faces(points, faces, canvas);
  }
}

// cv::moments(frame, binaryImage=true)'s m00, m10, m01 with its arithmetic: integer sums per
// 32x32 tile of the frame, scaled by 1/255 and accumulated tile by tile, row by row (tiles
// outside the canvas are empty and add exact zeros).
cv::Moments binary_moments(const Canvas& canvas) {
  cv::Moments m;
  const double to_binary = 1. / kBinaryPixel;
  const int tx0 = canvas.box.x / kMomentTile * kMomentTile, ty0 = canvas.box.y / kMomentTile * kMomentTile;
  for (int ty = ty0; ty < canvas.box.y + canvas.box.height; ty += kMomentTile)
    for (int tx = tx0; tx < canvas.box.x + canvas.box.width; tx += kMomentTile) {
      int count = 0, sum_x = 0, sum_y = 0;  // in tile coordinates
      const int x_begin = std::max(tx, canvas.box.x), x_end = std::min(tx + kMomentTile, canvas.box.x + canvas.box.width);
      const int y_begin = std::max(ty, canvas.box.y), y_end = std::min(ty + kMomentTile, canvas.box.y + canvas.box.height);
      for (int y = y_begin; y < y_end; ++y) {
        const uint8_t* row = canvas.pixels.ptr<uint8_t>(y - canvas.box.y) - canvas.box.x;
        int row_count = 0;
        for (int x = x_begin; x < x_end; ++x) {
          const int on = row[x] != 0;
          row_count += on, sum_x += (x - tx) * on;
        }
        count += row_count, sum_y += (y - ty) * row_count;
      }
      // cv::moments' integer tile sums weigh each pixel 255; the products stay well inside int.
      count *= kBinaryPixel, sum_x *= kBinaryPixel, sum_y *= kBinaryPixel;
      if (count == 0) continue;
      const double m00 = count * to_binary, m10 = sum_x * to_binary, m01 = sum_y * to_binary;
      m.m00 += m00;
      m.m10 += m10 + tx * m00;
      m.m01 += m01 + ty * m00;
    }
  return m;
}

}  // namespace

MeshEdges mesh_edges(const Faces& faces) {
  // A counting sort by lower vertex, then the few edges of each vertex sorted: linear overall.
  const int32_t vertex_count = faces.size() ? faces.maxCoeff() + 1 : 0;
  const auto edge_ends = [&](Eigen::Index f, int side) {
    const int32_t a = faces(f, side), b = faces(f, (side + 1) % 3);
    return std::array<int32_t, 2>{std::min(a, b), std::max(a, b)};
  };
  std::vector<int32_t> first(static_cast<std::size_t>(vertex_count) + 1, 0);  // where each vertex's edges start
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int side = 0; side < 3; ++side) ++first[edge_ends(f, side)[0] + 1];
  for (std::size_t v = 1; v < first.size(); ++v) first[v] += first[v - 1];
  std::vector<int32_t> uppers(3 * static_cast<std::size_t>(faces.rows()));
  std::vector<int32_t> next_free(first.begin(), first.end() - 1);
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int side = 0; side < 3; ++side) {
      const auto ends = edge_ends(f, side);
      uppers[next_free[ends[0]]++] = ends[1];
    }
  MeshEdges edges;
  for (int32_t lower = 0; lower < vertex_count; ++lower) {
    const auto begin = uppers.begin() + first[lower], end = uppers.begin() + first[lower + 1];
    std::sort(begin, end);
    for (auto run = begin; run != end;) {
      const auto run_end = std::find_if(run, end, [&](int32_t upper) { return upper != *run; });
      edges.ends.push_back({lower, *run});
      edges.odd.push_back(static_cast<uint8_t>((run_end - run) % 2));
      run = run_end;
    }
  }
  return edges;
}

std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces,
                                                   const MeshEdges& edges, const Intrinsics& k, int rows, int cols) {
  if ((cam_verts.col(2).array() <= kNearPlane).any()) return std::nullopt;
  if (faces.rows() == 0 || rows <= 0 || cols <= 0) return std::nullopt;
  const std::vector<cv::Point> points = outline_pixels(cam_verts, k);
  const DrawingArea area = drawing_area(points, faces, rows, cols);
  Canvas canvas{cv::Mat::zeros(area.box.size(), CV_8U), area.box, cols, rows, !area.inside_frame};
  draw_faces(points, faces, edges, canvas);
  const cv::Moments m = binary_moments(canvas);
  if (!(m.m00 > 0)) return std::nullopt;
  return Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00);
}

cv::Mat draw_silhouette(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k, int rows, int cols) {
  cv::Mat frame = cv::Mat::zeros(rows, cols, CV_8U);
  if (faces.rows() == 0 || rows <= 0 || cols <= 0) return frame;
  if ((cam_verts.col(2).array() <= kNearPlane).any()) return frame;  // projections could overflow the scan
  const std::vector<cv::Point> points = outline_pixels(cam_verts, k);
  const DrawingArea area = drawing_area(points, faces, rows, cols);
  Canvas canvas{frame(area.box), area.box, cols, rows, !area.inside_frame};
  draw_faces(points, faces, mesh_edges(faces), canvas);
  return frame;
}

std::optional<Eigen::Vector2d> silhouette_centroid(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   int rows, int cols) {
  return silhouette_centroid(cam_verts, faces, mesh_edges(faces), k, rows, cols);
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
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(nearest - 1), z.end());
  std::sort(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(nearest));  // numpy sums them in this order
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
Eigen::Vector3d centre_silhouette(const Vertices& cam_verts, const Faces& faces, const MeshEdges& edges,
                                  const Intrinsics& k, int rows, int cols, const Eigen::Vector2d& centroid,
                                  const Eigen::Vector3d& t) {
  const auto drawn = silhouette_centroid(translated(cam_verts, t), faces, edges, k, rows, cols);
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

std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const MeshEdges& edges,
                                                   const Intrinsics& k, const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options) {
  if (mask.type() != CV_8U || depth.type() != CV_32F || mask.size() != depth.size()) return std::nullopt;
  const DepthSamples samples = sample_depths(mask, depth, centroid, options);
  if (samples.size() == 0 || samples.size() < static_cast<std::size_t>(options.min_samples) || cam_verts.rows() == 0)
    return std::nullopt;

  // First guess: the origin on the centroid's ray, the mesh's front at the median measured depth.
  const double measured = static_cast<double>(numpy_median(samples.z));
  Eigen::Vector3d t = pixel_ray(k, centroid.x(), centroid.y()) * (measured - front_depth(cam_verts));

  const RaySamples rays = pick_rays(samples, k, options.max_rays);
  for (int i = 0; i < kCorrections; ++i) {
    t = centre_silhouette(cam_verts, faces, edges, k, mask.rows, mask.cols, centroid, t);
    t = match_cast_depths(cam_verts, faces, rays, options.min_samples, t);
    if (t.z() <= options.min_depth) return std::nullopt;  // cast depths far behind the measured ones
  }
  return t;
}

std::optional<Eigen::Vector3d> position_from_depth(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k,
                                                   const cv::Mat& mask, const Eigen::Vector2d& centroid,
                                                   const cv::Mat& depth, const PositionOptions& options) {
  return position_from_depth(cam_verts, faces, mesh_edges(faces), k, mask, centroid, depth, options);
}

}  // namespace vrp
