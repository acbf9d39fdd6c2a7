// The position-from-depth stage: its pieces on made-up geometry, then parity with the Python
// reference's golden frames (native_plugin/tests/data/tracking/<prop>/golden.json).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bundle/bundle.hpp"
#include "position/position.hpp"

namespace {

using vrp::Faces;
using vrp::Intrinsics;
using vrp::Vertices;

constexpr double kMillimetre = 1e-3;
constexpr float kDepthScale = 0.001f;  // golden depth PNGs are uint16 millimetres

// The reference camera: RealSense D435 colour at 848x480.
Intrinsics realsense() {
  Intrinsics k;
  k.fx = 622.084, k.fy = 622.154, k.cx = 426.034, k.cy = 245.07, k.width = 848, k.height = 480;
  return k;
}

// A round-numbered camera for exact pixel arithmetic: 100 px per unit at depth 1, centre at 0.
Intrinsics unit_camera(int width, int height) {
  Intrinsics k;
  k.fx = 100, k.fy = 100, k.cx = 0, k.cy = 0, k.width = width, k.height = height;
  return k;
}

Vertices rows_of(std::initializer_list<std::array<double, 3>> points) {
  Vertices v(static_cast<Eigen::Index>(points.size()), 3);
  Eigen::Index i = 0;
  for (const auto& p : points) v.row(i++) << p[0], p[1], p[2];
  return v;
}

Faces faces_of(std::initializer_list<std::array<int32_t, 3>> corners) {
  Faces f(static_cast<Eigen::Index>(corners.size()), 3);
  Eigen::Index i = 0;
  for (const auto& c : corners) f.row(i++) << c[0], c[1], c[2];
  return f;
}

Vertices translated(const Vertices& v, const Eigen::Vector3d& t) { return v.rowwise() + t.transpose(); }

// A closed box of half-sides (a, b, c) around the origin, faces counter-clockwise from outside.
void make_box(double a, double b, double c, Vertices& verts, Faces& faces) {
  verts = rows_of({{-a, -b, -c}, {a, -b, -c}, {a, b, -c}, {-a, b, -c}, {-a, -b, c}, {a, -b, c}, {a, b, c}, {-a, b, c}});
  faces = faces_of({{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                    {3, 7, 6}, {3, 6, 2}, {0, 4, 7}, {0, 7, 3}, {1, 2, 6}, {1, 6, 5}});
}

// Rz(c) Ry(b) Rx(a), as the reference's euler_xyz.
Eigen::Matrix3d euler_xyz(double a, double b, double c) {
  return (Eigen::AngleAxisd(c, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// The depth image (metres, 0 = no surface) of a mesh, one ray per pixel of the region it can cover.
cv::Mat render_depth(const Vertices& cam_verts, const Faces& faces, const Intrinsics& k) {
  cv::Mat depth = cv::Mat::zeros(k.height, k.width, CV_32F);
  std::vector<cv::Point> pixels;
  cv::Mat reach = vrp::draw_silhouette(cam_verts, faces, k, k.height, k.width);
  const cv::Rect box = cv::boundingRect(reach);
  Vertices dirs(static_cast<Eigen::Index>(box.area()), 3);
  Eigen::Index n = 0;
  for (int v = box.y; v < box.y + box.height; ++v)
    for (int u = box.x; u < box.x + box.width; ++u) {
      dirs.row(n++) << (u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0;
      pixels.emplace_back(u, v);
    }
  const Eigen::VectorXd z = vrp::ray_mesh_depths(dirs, cam_verts, faces);
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(z(i))) depth.at<float>(pixels[i]) = static_cast<float>(z(i));
  return depth;
}

Eigen::Vector2d mask_centroid(const cv::Mat& mask) {
  const cv::Moments m = cv::moments(mask, true);
  return {m.m10 / m.m00, m.m01 / m.m00};
}

// ---- ray casting ------------------------------------------------------------------------------

TEST(Position, RayHitsATriangleAtItsDepth) {
  const Vertices tri = rows_of({{-1, -1, 2}, {1, -1, 2}, {0, 1, 2}});
  const Vertices dirs = rows_of({{0, 0, 1}, {0.1, -0.2, 1}, {0, 0, 2}});
  const Eigen::VectorXd z = vrp::ray_mesh_depths(dirs, tri, faces_of({{0, 1, 2}}));
  EXPECT_DOUBLE_EQ(z(0), 2.0);
  EXPECT_DOUBLE_EQ(z(1), 2.0);
  EXPECT_DOUBLE_EQ(z(2), 2.0);  // camera z, whatever the direction's length
}

TEST(Position, RayMissGivesNaN) {
  const Vertices tri = rows_of({{-1, -1, 2}, {1, -1, 2}, {0, 1, 2}});
  const Vertices dirs = rows_of({{2, 0, 1}, {0, 0, -1}, {1, 0, 0}});  // beside, behind, along the plane
  const Eigen::VectorXd z = vrp::ray_mesh_depths(dirs, tri, faces_of({{0, 1, 2}}));
  for (Eigen::Index i = 0; i < z.size(); ++i) EXPECT_TRUE(std::isnan(z(i))) << i;
}

TEST(Position, RayTakesTheNearestOfStackedTriangles) {
  const Vertices tris = rows_of({{-1, -1, 3}, {1, -1, 3}, {0, 1, 3}, {-1, -1, 1.5}, {1, -1, 1.5}, {0, 1, 1.5}});
  const Eigen::VectorXd z = vrp::ray_mesh_depths(rows_of({{0, 0, 1}}), tris, faces_of({{0, 1, 2}, {3, 4, 5}}));
  EXPECT_DOUBLE_EQ(z(0), 1.5);
}

// The reference's test without culling, to hold the culled one to.
double uncull_depth(const Eigen::Vector3d& d, const Vertices& v, const Faces& f) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    const Eigen::Vector3d a = v.row(f(i, 0)), e1 = Eigen::Vector3d(v.row(f(i, 1))) - a,
                          e2 = Eigen::Vector3d(v.row(f(i, 2))) - a, s = -a;
    const Eigen::Vector3d p(d.y() * e2.z() - d.z() * e2.y(), d.z() * e2.x() - d.x() * e2.z(),
                            d.x() * e2.y() - d.y() * e2.x());
    const Eigen::Vector3d q(s.y() * e1.z() - s.z() * e1.y(), s.z() * e1.x() - s.x() * e1.z(),
                            s.x() * e1.y() - s.y() * e1.x());
    const double det = e1.x() * p.x() + e1.y() * p.y() + e1.z() * p.z();
    if (!(std::abs(det) > 1e-12)) continue;
    const double inv = 1.0 / det, u = (s.x() * p.x() + s.y() * p.y() + s.z() * p.z()) * inv,
                 w = (d.x() * q.x() + d.y() * q.y() + d.z() * q.z()) * inv,
                 dist = (e2.x() * q.x() + e2.y() * q.y() + e2.z() * q.z()) * inv;
    if (u >= 0 && w >= 0 && u + w <= 1 && dist > 0) best = std::min(best, dist);
  }
  return std::isfinite(best) ? best * d.z() : std::numeric_limits<double>::quiet_NaN();
}

TEST(Position, CullingNeverChangesADepth) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> spread(-0.3, 0.3);
  Vertices verts(300, 3);
  for (Eigen::Index i = 0; i < verts.rows(); ++i) verts.row(i) << spread(rng), spread(rng), 0.4 + spread(rng);
  verts.row(0) << 0.1, 0.0, -0.2;  // a corner behind the camera: its faces cannot be culled
  Faces faces(400, 3);
  std::uniform_int_distribution<int32_t> corner(0, static_cast<int32_t>(verts.rows() - 1));
  for (Eigen::Index i = 0; i < faces.rows(); ++i) faces.row(i) << corner(rng), corner(rng), corner(rng);
  Vertices dirs(500, 3);
  for (Eigen::Index i = 0; i < dirs.rows(); ++i) dirs.row(i) << spread(rng), spread(rng), 1.0;
  dirs.row(0) << 0.2, 0.1, -1.0;  // backwards: never culled either
  // rays through corners and edge midpoints: the ties a box test could get wrong
  for (Eigen::Index i = 1; i < 100; ++i) {
    const Eigen::Vector3d p = 0.5 * (Eigen::Vector3d(verts.row(faces(i, 0))) + Eigen::Vector3d(verts.row(faces(i, i % 2 + 1))));
    if (p.z() > 0) dirs.row(i) = p.transpose() / p.z();
  }
  const Eigen::VectorXd culled = vrp::ray_mesh_depths(dirs, verts, faces);
  int hits = 0;
  for (Eigen::Index r = 0; r < dirs.rows(); ++r) {
    const double plain = uncull_depth(dirs.row(r).transpose(), verts, faces);
    if (std::isnan(plain)) {
      EXPECT_TRUE(std::isnan(culled(r))) << r;
    } else {
      EXPECT_EQ(culled(r), plain) << r;
      ++hits;
    }
  }
  EXPECT_GT(hits, 100);
}

// ---- silhouettes ------------------------------------------------------------------------------

TEST(Position, SquareSilhouetteCoversItsPixelsBordersIncluded) {
  const Intrinsics k = unit_camera(40, 30);
  // Pixels 10..20 in u, 5..15 in v, at depth 1.
  const Vertices square = rows_of({{0.10, 0.05, 1}, {0.20, 0.05, 1}, {0.20, 0.15, 1}, {0.10, 0.15, 1}});
  const Faces halves = faces_of({{0, 1, 2}, {0, 2, 3}});
  const cv::Mat drawn = vrp::draw_silhouette(square, halves, k, 30, 40);
  ASSERT_EQ(drawn.type(), CV_8U);
  EXPECT_EQ(cv::countNonZero(drawn), 11 * 11);
  EXPECT_EQ(cv::boundingRect(drawn), cv::Rect(10, 5, 11, 11));
  double lo, hi;
  cv::minMaxLoc(drawn, &lo, &hi);
  EXPECT_EQ(hi, 1.0);  // 0/1, not 0/255

  const auto centroid = vrp::silhouette_centroid(square, halves, k, 30, 40);
  ASSERT_TRUE(centroid.has_value());
  EXPECT_DOUBLE_EQ(centroid->x(), 15.0);
  EXPECT_DOUBLE_EQ(centroid->y(), 10.0);
}

// A 10 x 8 x 6 cm box turned by the reference's euler_xyz(0.4, 0.7, 0.2), as numpy computed it.
Vertices turned_box() {
  return rows_of({{-0.059762174525949174, -0.03778600510217859, -0.0008368478643851165},
                  {0.015197451982102695, -0.02259093655101457, -0.06525861658815421},
                  {0.02022808488356666, 0.05361236808237554, -0.04143113045215038},
                  {-0.05473154162448521, 0.038417299531211514, 0.022990638271618714},
                  {-0.02022808488356666, -0.05361236808237554, 0.04143113045215038},
                  {0.05473154162448521, -0.038417299531211514, -0.022990638271618714},
                  {0.059762174525949174, 0.03778600510217859, 0.0008368478643851165},
                  {-0.015197451982102695, 0.02259093655101457, 0.06525861658815421}});
}

// cv::fillPoly over the faces in one call, from quarter-pixel projections as the reference.
cv::Mat fill_poly(const Vertices& placed, const Faces& faces, const Intrinsics& k) {
  std::vector<std::vector<cv::Point>> polygons;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    std::vector<cv::Point> corners;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d p = placed.row(faces(f, c));
      corners.emplace_back(static_cast<int>(std::nearbyint((k.fx * p.x() / p.z() + k.cx) * 4)),
                           static_cast<int>(std::nearbyint((k.fy * p.y() / p.z() + k.cy) * 4)));
    }
    polygons.push_back(corners);
  }
  cv::Mat drawn = cv::Mat::zeros(k.height, k.width, CV_8U);
  cv::fillPoly(drawn, polygons, cv::Scalar(1), cv::LINE_8, 2);
  return drawn;
}

TEST(Position, SilhouetteIsTheReferencesSingleFillPolyCall) {
  // One cv::fillPoly call over all faces fills the parity of all their edges (overlaps cancel,
  // outlines stay). Inside the frame every OpenCV version draws the same: compare with it.
  const Intrinsics k = realsense();
  Vertices unused;
  Faces faces;
  make_box(0.05, 0.04, 0.03, unused, faces);
  const Vertices placed = translated(turned_box(), {0.02, 0.01, 0.5});
  const cv::Mat direct = fill_poly(placed, faces, k);
  const cv::Mat drawn = vrp::draw_silhouette(placed, faces, k, k.height, k.width);
  EXPECT_EQ(cv::countNonZero(drawn != direct), 0);
  EXPECT_LT(cv::countNonZero(direct), 0.6 * cv::boundingRect(direct).area());  // mostly the wireframe

  const auto centroid = vrp::silhouette_centroid(placed, faces, k, k.height, k.width);
  const cv::Moments m = cv::moments(direct, true);
  ASSERT_TRUE(centroid.has_value());
  EXPECT_EQ(centroid->x(), m.m10 / m.m00);  // cv::moments' own arithmetic, to the bit
  EXPECT_EQ(centroid->y(), m.m01 / m.m00);
}

TEST(Position, TriangleSoupSilhouetteIsFillPolys) {
  // Open, overlapping, degenerate and repeated faces: edges shared by odd and even counts.
  const Intrinsics k = realsense();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> spread(-0.08, 0.08);
  Vertices verts(60, 3);
  for (Eigen::Index i = 0; i < verts.rows(); ++i) verts.row(i) << spread(rng), spread(rng), 0.6 + spread(rng);
  std::uniform_int_distribution<int32_t> corner(0, 59);
  Faces faces(150, 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) faces.row(f) << corner(rng), corner(rng), corner(rng);
  faces.row(1) = faces.row(0), faces.row(2) << faces(0, 1), faces(0, 0), faces(0, 2);  // the same face thrice
  faces.row(3) << 4, 4, 5;                                                             // a sliver
  EXPECT_EQ(cv::countNonZero(vrp::draw_silhouette(verts, faces, k, k.height, k.width) != fill_poly(verts, faces, k)), 0);
}

TEST(Position, MeshEdgesListEachEdgeOnceWithItsParity) {
  Vertices verts;
  Faces faces;
  make_box(1, 1, 1, verts, faces);
  const vrp::MeshEdges closed = vrp::mesh_edges(faces);
  EXPECT_EQ(closed.ends.size(), 18u);  // 12 faces x 3 / 2
  EXPECT_EQ(std::count(closed.odd.begin(), closed.odd.end(), 1), 0);
  const vrp::MeshEdges one = vrp::mesh_edges(faces_of({{2, 0, 1}}));
  ASSERT_EQ(one.ends.size(), 3u);
  EXPECT_EQ(one.ends[0], (std::array<int32_t, 2>{0, 1}));
  EXPECT_EQ(std::count(one.odd.begin(), one.odd.end(), 1), 3);
}

TEST(Position, SilhouetteCutByTheFrameIsTheReferences) {
  // At the frame's border OpenCV versions clip differently (Debian's 4.6 is a few pixels off);
  // these are the reference's (opencv-python 4.12) pixel counts and centroids.
  const Intrinsics k = realsense();
  Vertices unused;
  Faces faces;
  make_box(0.05, 0.04, 0.03, unused, faces);
  struct Case {
    Eigen::Vector3d t;
    int pixels;
    double u, v;
  };
  for (const Case& c : {Case{{-0.35, 0.2, 0.5}, 276, 19.692028985507246, 450.3659420289855},
                        Case{{0.36, -0.2, 0.45}, 120, 838.6, 18.808333333333334}}) {
    const Vertices placed = translated(turned_box(), c.t);
    EXPECT_EQ(cv::countNonZero(vrp::draw_silhouette(placed, faces, k, k.height, k.width)), c.pixels) << c.t.transpose();
    const auto centroid = vrp::silhouette_centroid(placed, faces, k, k.height, k.width);
    ASSERT_TRUE(centroid.has_value());
    EXPECT_DOUBLE_EQ(centroid->x(), c.u);
    EXPECT_DOUBLE_EQ(centroid->y(), c.v);
  }
}

TEST(Position, NoCentroidBehindTheCameraOrOffTheFrame) {
  const Intrinsics k = unit_camera(40, 30);
  const Faces one = faces_of({{0, 1, 2}});
  EXPECT_FALSE(vrp::silhouette_centroid(rows_of({{0.1, 0.1, 1}, {0.2, 0.1, 1}, {0.1, 0.2, 0.0005}}), one, k, 30, 40));
  EXPECT_FALSE(vrp::silhouette_centroid(rows_of({{5, 5, 1}, {6, 5, 1}, {5, 6, 1}}), one, k, 30, 40));
  EXPECT_EQ(cv::countNonZero(vrp::draw_silhouette(rows_of({{5, 5, 1}, {6, 5, 1}, {5, 6, 1}}), one, k, 30, 40)), 0);
}

// ---- position ---------------------------------------------------------------------------------

TEST(Position, TooFewDepthSamplesGiveNoAnswer) {
  const Intrinsics k = realsense();
  Vertices verts;
  Faces faces;
  make_box(0.05, 0.05, 0.05, verts, faces);
  cv::Mat mask = cv::Mat::zeros(k.height, k.width, CV_8U), depth = cv::Mat::zeros(k.height, k.width, CV_32F);
  mask(cv::Rect(400, 200, 30, 30)).setTo(1);  // segmented, but only 4 pixels have depth
  for (int i = 0; i < 4; ++i) depth.at<float>(210, 410 + i) = 0.5f;
  EXPECT_FALSE(vrp::position_from_depth(verts, faces, k, mask, {415, 215}, depth));
  depth.at<float>(211, 410) = 0.5f;  // the fifth is enough
  EXPECT_TRUE(vrp::position_from_depth(verts, faces, k, mask, {415, 215}, depth));
}

// Renders a box at `truth` (vertices already turned) and finds it again from the depth image.
double box_position_error(const Vertices& turned, const Faces& faces, const Eigen::Vector3d& truth) {
  const Intrinsics k = realsense();
  const cv::Mat depth = render_depth(translated(turned, truth), faces, k);
  const cv::Mat mask = depth > 0;
  const auto t = vrp::position_from_depth(turned, faces, k, mask, mask_centroid(mask), depth);
  return t ? (*t - truth).norm() : std::numeric_limits<double>::infinity();
}

TEST(Position, FindsABoxRenderedAtAKnownPlace) {
  Vertices box;
  Faces faces;
  make_box(0.06, 0.04, 0.03, box, faces);
  EXPECT_LT(box_position_error(box, faces, {0.0, 0.0, 0.7}), kMillimetre);
  EXPECT_LT(box_position_error(box * euler_xyz(0.0, 0.0, 0.3).transpose(), faces, {0.0, 0.0, 0.5}), kMillimetre);
  // Off the axis the reference's "silhouette" (one fillPoly call over all faces: the parity of
  // overlapping faces, mostly the wireframe) has its centroid off the true one's, and the
  // reference itself is 2.7 mm off here (0.3 mm with a filled silhouette).
  EXPECT_LT(box_position_error(box * euler_xyz(0.0, 0.0, 0.3).transpose(), faces, {0.05, -0.03, 0.7}),
            5 * kMillimetre);
}

// ---- parity with the reference ----------------------------------------------------------------

Eigen::Matrix3d matrix_of(const nlohmann::json& rows) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = rows.at(r).at(c).get<double>();
  return m;
}

cv::Mat read_image(const std::filesystem::path& path) {
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(image.empty()) << "cannot read " << path;
  return image;
}

// uint16 millimetres -> float32 metres, as the reference (a float32 product).
cv::Mat depth_metres(const cv::Mat& millimetres) {
  cv::Mat metres(millimetres.size(), CV_32F);
  for (int v = 0; v < millimetres.rows; ++v)
    for (int u = 0; u < millimetres.cols; ++u)
      metres.at<float>(v, u) = static_cast<float>(millimetres.at<uint16_t>(v, u)) * kDepthScale;
  return metres;
}

TEST(Position, MatchesTheReferenceOnGoldenFrames) {
  const std::filesystem::path root(VRP_TEST_TRACKING_DIR);
  int props = 0;
  for (const auto& entry : std::filesystem::directory_iterator(root)) {
    const std::filesystem::path golden_file = entry.path() / "golden.json";
    if (!entry.is_directory() || !std::filesystem::exists(golden_file)) continue;
    ++props;
    const std::string prop = entry.path().filename().string();
    std::ifstream in(golden_file);
    const nlohmann::json golden = nlohmann::json::parse(in);
    const vrp::PropBundle bundle = vrp::load_bundle(VRP_TEST_PROPS_DIR "/" + prop);
    const vrp::MeshEdges edges = vrp::mesh_edges(bundle.model.faces);
    const nlohmann::json& ki = golden.at("intrinsics");
    Intrinsics k;
    k.fx = ki.at("fx"), k.fy = ki.at("fy"), k.cx = ki.at("cx"), k.cy = ki.at("cy");
    k.width = ki.at("width"), k.height = ki.at("height");

    double worst = 0;
    int compared = 0;
    for (const nlohmann::json& frame : golden.at("frames")) {
      const cv::Mat sections = read_image(entry.path() / frame.at("sections").get<std::string>());
      const cv::Mat depth = depth_metres(read_image(entry.path() / frame.at("depth").get<std::string>()));
      ASSERT_EQ(sections.type(), CV_8U);
      const cv::Mat mask = sections != 255;
      const std::vector<float> weights = frame.at("weights_network").get<std::vector<float>>();
      const Vertices cam_verts = bundle.model.deformed(weights) * matrix_of(frame.at("R_network")).transpose();
      const Eigen::Vector2d centroid(frame.at("centroid").at(0).get<double>(), frame.at("centroid").at(1).get<double>());
      const auto t = vrp::position_from_depth(cam_verts, bundle.model.faces, edges, k, mask, centroid, depth);
      const auto t_plain = vrp::position_from_depth(cam_verts, bundle.model.faces, k, mask, centroid, depth);
      EXPECT_EQ(t.has_value(), t_plain.has_value());
      if (t && t_plain) {
        EXPECT_EQ(*t, *t_plain);  // the overloads are one computation
      }
      if (frame.at("position").is_null()) {
        EXPECT_FALSE(t.has_value()) << prop << " " << frame.at("depth");
        continue;
      }
      ASSERT_TRUE(t.has_value()) << prop << " " << frame.at("depth");
      const Eigen::Vector3d expected(frame.at("position").at(0).get<double>(), frame.at("position").at(1).get<double>(),
                                     frame.at("position").at(2).get<double>());
      const double error = (*t - expected).norm();
      EXPECT_LT(error, kMillimetre) << prop << " " << frame.at("depth") << ": " << t->transpose();
      worst = std::max(worst, error);
      ++compared;
    }
    EXPECT_GT(compared, 0) << prop << ": no frame with a position";
    std::cout << "[ position ] " << prop << ": " << compared << " frames, max |t - golden| = " << worst << " m\n";
  }
  EXPECT_GT(props, 0) << "no golden data under " << root << " (it is shipped in the repository)";
}

}  // namespace
