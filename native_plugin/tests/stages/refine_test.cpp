// The depth-refinement stage: a box rendered at a known pose (a small ray caster below) is found
// again from a start well off, and the golden frames of every prop refine as the Python reference
// did (python/vrprop/track/refine.py, via python/vrprop/track/golden.py).
#include "refine/refine.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bundle/bundle.hpp"
#include "golden.hpp"

namespace vrp {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr uint8_t kBackground = 255;

Matrix3d turn(double deg, const Vector3d& axis) { return Eigen::AngleAxisd(deg * kPi / 180.0, axis.normalized()).toRotationMatrix(); }

using golden::rms_vertex_m;  // RMS distance between the mesh's vertices placed by two poses
using golden::rotation_deg;

// ---------------------------------------------------------------------------------------------
// A box whose six faces are six sections, and a ray caster that renders it.

PropModel box_model(const Vector3d& size) {
  PropModel model;
  model.name = "test-box";
  model.vertices.resize(24, 3);
  model.faces.resize(12, 3);
  const Vector3d half = size / 2;
  int face = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {1.0, -1.0}) {
      // u x v = the outward normal, so corners in (u, v) order are counter-clockwise from outside
      Vector3d u = Vector3d::Unit((axis + 1) % 3), v = Vector3d::Unit((axis + 2) % 3);
      if (sign < 0) std::swap(u, v);
      const Vector3d centre = sign * half[axis] * Vector3d::Unit(axis);
      const double hu = half.dot(u), hv = half.dot(v);
      const int base = 4 * face;
      const std::array<std::pair<double, double>, 4> corners = {{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
      for (int c = 0; c < 4; ++c)
        model.vertices.row(base + c) = (centre + corners[c].first * hu * u + corners[c].second * hv * v).transpose();
      model.faces.row(2 * face) << base, base + 1, base + 2;
      model.faces.row(2 * face + 1) << base, base + 2, base + 3;
      for (int c = 0; c < 4; ++c) model.vertex_sections.push_back(face);
      ++face;
    }
  }
  return model;
}

Intrinsics test_camera() {
  Intrinsics k;
  k.fx = k.fy = 400;
  k.cx = 159.5;
  k.cy = 119.5;
  k.width = 320;
  k.height = 240;
  return k;
}

struct Render {
  cv::Mat sections, depth;
};

// Moller-Trumbore: the ray's parameter at the triangle, or infinity on a miss.
double ray_triangle(const Vector3d& d, const Vector3d& p0, const Vector3d& p1, const Vector3d& p2) {
  const Vector3d e1 = p1 - p0, e2 = p2 - p0, h = d.cross(e2);
  const double det = e1.dot(h);
  if (std::abs(det) < 1e-15) return std::numeric_limits<double>::infinity();
  const double f = 1 / det, u = f * (-p0).dot(h);
  const Vector3d s = -p0, qv = s.cross(e1);
  const double v = f * d.dot(qv);
  if (u < 0 || u > 1 || v < 0 || u + v > 1) return std::numeric_limits<double>::infinity();
  const double along = f * e2.dot(qv);
  return along > 0 ? along : std::numeric_limits<double>::infinity();
}

Render render(const PropModel& model, const Matrix3d& R, const Vector3d& t, const Intrinsics& k) {
  Render out{cv::Mat(k.height, k.width, CV_8U, cv::Scalar(kBackground)), cv::Mat(k.height, k.width, CV_32F, cv::Scalar(0))};
  std::vector<Vector3d> cam(model.vertices.rows());
  for (Eigen::Index i = 0; i < model.vertices.rows(); ++i) cam[i] = R * model.vertices.row(i).transpose() + t;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const Vector3d d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1);  // z = 1: the ray parameter is the depth
      double nearest = std::numeric_limits<double>::infinity();
      for (Eigen::Index f = 0; f < model.faces.rows(); ++f) {
        const double hit = ray_triangle(d, cam[model.faces(f, 0)], cam[model.faces(f, 1)], cam[model.faces(f, 2)]);
        if (hit < nearest) {
          nearest = hit;
          out.sections.at<uint8_t>(v, u) = static_cast<uint8_t>(model.vertex_sections[model.faces(f, 0)]);
        }
      }
      if (std::isfinite(nearest)) out.depth.at<float>(v, u) = static_cast<float>(nearest);
    }
  return out;
}

class BoxRefineTest : public ::testing::Test {
 protected:
  const PropModel model = box_model(Vector3d(0.08, 0.06, 0.04));
  const Intrinsics k = test_camera();
  const Matrix3d R_true = turn(35, Vector3d::UnitX()) * turn(-40, Vector3d::UnitY());
  const Vector3d t_true = Vector3d(0.01, -0.005, 0.45);
  const Render frame = render(model, R_true, t_true, k);

  DepthRefiner refiner(const RefineOptions& options = {}) const {
    return DepthRefiner(model, k, options, make_surface_samples(model, 4000, 0));
  }
  // 12 degrees and 1.5 cm off the truth.
  Pose start_off() const {
    return Pose{turn(12, Vector3d(0.3, -0.8, 0.5)) * R_true, t_true + 0.015 * Vector3d(1, 1, -1).normalized(), {}};
  }
  void expect_near_truth(const Refinement& r, double deg, double metres) const {
    EXPECT_TRUE(r.accepted);
    EXPECT_LT(rotation_deg(r.pose.R, R_true), deg);
    EXPECT_LT((r.pose.t - t_true).norm(), metres);
  }
};

TEST_F(BoxRefineTest, RecoversThePoseFromAStartWellOff) {
  const Refinement r = refiner().refine(frame.sections, frame.depth, start_off(), std::nullopt);
  expect_near_truth(r, 0.5, 0.002);
  EXPECT_EQ(r.points, 1200);
  EXPECT_LT(r.residual_m, 0.0005);
}

TEST_F(BoxRefineTest, FlipSearchFindsAHalfTurn) {
  // The box's own shape allows a half turn about its long axis; only the sections tell.
  const Pose flipped{R_true * turn(180, Vector3d::UnitX()) * turn(4, Vector3d(1, 2, 3)), t_true + Vector3d(0.003, 0, 0), {}};
  RefineOptions always;
  always.turns_when_cost_above = 0;
  expect_near_truth(refiner(always).refine(frame.sections, frame.depth, flipped, std::nullopt), 0.5, 0.002);
  // The default runs it only for a poor fit, which a flip is.
  expect_near_truth(refiner().refine(frame.sections, frame.depth, flipped, std::nullopt), 0.5, 0.002);
  RefineOptions never;
  never.turns = false;
  EXPECT_GT(rotation_deg(refiner(never).refine(frame.sections, frame.depth, flipped, std::nullopt).pose.R, R_true), 90);
  RefineOptions only_when_awful;
  only_when_awful.turns_when_cost_above = 1.0;  // metres: no fit is that poor
  EXPECT_GT(rotation_deg(refiner(only_when_awful).refine(frame.sections, frame.depth, flipped, std::nullopt).pose.R, R_true), 90);
}

TEST_F(BoxRefineTest, LastFramesPoseIsAStartToo) {
  // A flip the fit alone cannot undo (the start must still pair enough points, else the start is returned).
  const Pose far{R_true * turn(180, Vector3d::UnitZ()), t_true, {}};
  const Refinement last{Pose{R_true * turn(2, Vector3d::UnitZ()), t_true + Vector3d(0, 0.002, 0), {}}, 0, 0.0005, true, {}};
  RefineOptions options;
  options.turns = false;
  EXPECT_GT(rotation_deg(refiner(options).refine(frame.sections, frame.depth, far, std::nullopt).pose.R, R_true), 90);
  expect_near_truth(refiner(options).refine(frame.sections, frame.depth, far, last), 0.5, 0.002);
}

TEST_F(BoxRefineTest, WhileTrackingTheFlipSearchRunsOnlyForAFitWorseThanTheLastFramesOne) {
  // The start and the last frame's pose both a half turn off: only the flip search brings it back,
  // and it runs only when the best fit costs more than turns_when_tracking_above x the last frame's.
  const Pose far{R_true * turn(180, Vector3d::UnitZ()), t_true, {}};
  const Refinement fitted_as_badly{far, 0, 1.0, true, {}};  // metres: the last frame fitted no better
  const Refinement fitted_well{far, 0, 0.0001, true, {}};
  EXPECT_GT(rotation_deg(refiner().refine(frame.sections, frame.depth, far, fitted_as_badly).pose.R, R_true), 90);
  expect_near_truth(refiner().refine(frame.sections, frame.depth, far, fitted_well), 0.5, 0.002);
  RefineOptions always;
  always.turns_when_tracking_above = 0;
  expect_near_truth(refiner(always).refine(frame.sections, frame.depth, far, fitted_as_badly), 0.5, 0.002);
}

TEST_F(BoxRefineTest, TooFewPointsReturnTheStart) {
  cv::Mat few(frame.sections.size(), CV_8U, cv::Scalar(kBackground));
  frame.sections(cv::Rect(150, 110, 5, 5)).copyTo(few(cv::Rect(150, 110, 5, 5)));
  const Pose start = start_off();
  const Refinement r = refiner().refine(few, frame.depth, start, std::nullopt);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.points, 25);
  EXPECT_TRUE(r.pose.R.isApprox(start.R, 0) && r.pose.t == start.t);
  EXPECT_TRUE(std::isnan(r.residual_m));
}

TEST_F(BoxRefineTest, NonFiniteStartReturnsTheStart) {
  Pose start = start_off();
  start.R(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const Refinement r = refiner().refine(frame.sections, frame.depth, start, std::nullopt);
  EXPECT_FALSE(r.accepted);
  EXPECT_TRUE(std::isnan(r.pose.R(1, 2)));
  EXPECT_EQ(r.pose.t, start.t);
}

TEST_F(BoxRefineTest, NanDepthCountsAsNoDepth) {
  cv::Mat with_nan = frame.depth.clone(), with_zero = frame.depth.clone();
  int holes = 0;
  for (int v = 0; v < with_nan.rows; v += 3)
    for (int u = 0; u < with_nan.cols; u += 5)
      if (frame.sections.at<uint8_t>(v, u) != kBackground) {
        with_nan.at<float>(v, u) = std::numeric_limits<float>::quiet_NaN();
        with_zero.at<float>(v, u) = 0;
        ++holes;
      }
  ASSERT_GT(holes, 100);
  RefineOptions all_points;
  all_points.max_points = 1 << 20;
  const DepthRefiner r = refiner(all_points);
  const Refinement a = r.refine(frame.sections, with_nan, start_off(), std::nullopt);
  const Refinement b = r.refine(frame.sections, with_zero, start_off(), std::nullopt);
  EXPECT_EQ(a.points, b.points);
  EXPECT_TRUE(a.pose.R.isApprox(b.pose.R, 1e-12));
  EXPECT_TRUE(a.pose.t.isApprox(b.pose.t, 1e-12));
  expect_near_truth(a, 0.5, 0.002);
}

TEST(SurfaceSamplesTest, SpreadOverTheSurfaceByArea) {
  const PropModel model = box_model(Vector3d(0.08, 0.06, 0.04));
  const SurfaceSamples s = make_surface_samples(model, 4000, 0);
  ASSERT_EQ(s.face.size(), 4000u);
  ASSERT_EQ(s.bary.size(), 4000u);
  std::vector<int> per_section(6, 0);
  for (size_t j = 0; j < s.face.size(); ++j) {
    EXPECT_NEAR(s.bary[j].sum(), 1.0, 1e-12);
    EXPECT_GE(s.bary[j].minCoeff(), 0.0);
    ++per_section[model.vertex_sections[model.faces(s.face[j], 0)]];
  }
  // faces 0.06 x 0.04 (x), 0.04 x 0.08 (y), 0.08 x 0.06 (z) of 0.0208 m^2 in all
  EXPECT_NEAR(per_section[0], 4000 * 0.0024 / 0.0208, 80);
  EXPECT_NEAR(per_section[2], 4000 * 0.0032 / 0.0208, 80);
  EXPECT_NEAR(per_section[4], 4000 * 0.0048 / 0.0208, 80);
  const SurfaceSamples again = make_surface_samples(model, 4000, 0);
  EXPECT_EQ(again.face, s.face);
}

// ---------------------------------------------------------------------------------------------
// Parity with the reference on the golden frames.

using json = nlohmann::json;

RefineOptions options_from(const json& j) {
  RefineOptions o;
  o.max_points = j.at("max_points");
  o.iterations = j.at("iterations");
  o.damping = j.at("damping");
  o.hold_weights = j.at("hold_weights");
  o.turns = j.at("turns");
  o.turn_evaluations = j.at("turn_evaluations");
  o.turn_points = j.at("turn_points");
  o.turn_ties = j.at("turn_ties");
  o.turn_ties_within = j.at("turn_ties_within");
  o.turn_margin = j.at("turn_margin");
  o.point_to_point = j.at("point_to_point");
  o.min_points = j.at("min_points");
  o.min_scale = j.at("min_scale");
  o.weight_prior = j.at("weight_prior");
  o.edge_jump = j.at("edge_jump");
  o.fit_cap = j.at("fit_cap");
  o.turns_when_cost_above = j.at("turns_when_cost_above");
  o.converged = j.at("converged");
  o.rejections = j.at("rejections");
  o.turns_when_tracking_above = j.at("turns_when_tracking_above");
  o.joined_deg = j.at("joined_deg");
  o.joined_weights = j.at("joined_weights");
  return o;
}

// Every golden frame under `root` refined as the reference refined it, its ties too; `all_ties`:
// the number of ties compared.
void expect_refined_as_reference(const char* root, size_t& all_ties) {
  all_ties = 0;
  for (const golden::Prop& p : golden::props(root)) {
    const std::string& prop = p.name;
    SCOPED_TRACE(prop);
    int compared = 0, residuals = 0;
    size_t tied = 0;
    const json& golden = p.doc;
    const PropBundle bundle = load_bundle(golden::bundle_folder(prop));
    const Intrinsics k = golden::intrinsics(p);
    SurfaceSamples samples;
    samples.face = golden.at("surface_samples").at("face").get<std::vector<int32_t>>();
    for (const json& b : golden.at("surface_samples").at("bary")) samples.bary.emplace_back(b.at(0).get<double>(), b.at(1).get<double>(), b.at(2).get<double>());
    // The tracker draws its own samples: the very ones the reference drew.
    const SurfaceSamples own = make_surface_samples(bundle.model);
    EXPECT_EQ(own.face, samples.face);
    ASSERT_EQ(own.bary.size(), samples.bary.size());
    for (size_t j = 0; j < own.bary.size(); ++j) ASSERT_LT((own.bary[j] - samples.bary[j]).norm(), 1e-15) << "sample " << j;
    const DepthRefiner refiner(bundle.model, k, options_from(golden.at("refine_options")), samples);
    double worst_deg = 0, worst_rms = 0;
    for (const json& frame : golden.at("frames")) {
      if (frame.at("refine").is_null()) continue;
      const json& expected = frame.at("refine");
      const cv::Mat sections = golden::image(p, frame, "sections");
      const cv::Mat depth = golden::depth_metres(p, frame);
      std::optional<Refinement> previous;
      if (!expected.at("previous").is_null()) {
        const json& last = expected.at("previous");
        previous = Refinement{golden::pose(last), 0, last.at("residual_m").get<double>(), true, {}};
      }
      const Refinement got = refiner.refine(sections, depth, golden::pose(expected.at("start")), previous);
      const auto compare = [&](const Refinement& fit, const json& want_json) {
        const Pose want = golden::pose(want_json);
        EXPECT_EQ(fit.accepted, want_json.at("accepted").get<bool>());
        EXPECT_EQ(fit.points, want_json.at("points").get<int>());
        EXPECT_EQ(fit.pairings, want_json.at("pairings").get<int>()) << "times the points were paired";
        const double deg = rotation_deg(fit.pose.R, want.R), rms = rms_vertex_m(bundle.model, fit.pose, want);
        EXPECT_LT(deg, 0.2);
        EXPECT_LT(rms, 0.0005);
        if (!want_json.at("residual_m").is_null()) {
          EXPECT_NEAR(fit.residual_m, want_json.at("residual_m").get<double>(), 1e-4);
          ++residuals;
        }
        worst_deg = std::max(worst_deg, deg);
        worst_rms = std::max(worst_rms, rms);
      };
      compare(got, expected.at("result"));
      const json& ties = expected.at("ties");
      ASSERT_EQ(got.ties.size(), ties.size()) << prop << ": the poses that fit about as well";
      for (size_t t = 0; t < ties.size(); ++t) compare(got.ties[t], ties.at(t));
      tied += ties.size();
      ++compared;
    }
    std::cout << "[ refine  ] " << prop << ": max rotation " << worst_deg << " deg, max RMS vertex " << worst_rms * 1000
              << " mm, " << tied << " ties\n";
    EXPECT_GT(compared, 0) << "no refined frame to compare";
    EXPECT_GT(residuals, 0) << "no residual to compare";
    all_ties += tied;
  }
}

TEST(RefineGoldenTest, MatchesTheReferenceOnEveryGoldenFrame) {
  size_t ties = 0;
  expect_refined_as_reference(VRP_TEST_TRACKING_DIR, ties);
}

// A deeply folded pizza whose best depth fit is a wrong pose: the poses fitting about as well are
// returned as the reference returned them.
TEST(RefineGoldenTest, ReturnsTheTiesOfTheReference) {
  size_t ties = 0;
  expect_refined_as_reference(VRP_TEST_TIES_DIR, ties);
  EXPECT_GT(ties, 0u);
}

}  // namespace
}  // namespace vrp
