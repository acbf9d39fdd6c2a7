// Depth refinement (python/vrprop/track/refine.py): the network's rotation and weights and the
// position from depth, fitted to the segmented pixels' depths by section-labelled point-to-plane
// ICP (Levenberg-Marquardt over a small rotation, the translation and the weights), with the
// flip search over quarter and half turns and the last frame's pose as a further start.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "bundle/bundle.hpp"

namespace vrp {

// The same options, defaults and meanings as the reference's RefineOptions.
struct RefineOptions {
  int max_points = 1200;
  int iterations = 20;
  double damping = 1e-3;
  int hold_weights = 5;
  bool turns = true;
  int turn_evaluations = 6;
  int turn_points = 600;
  // The flip search fits in full at most turn_ties of its brief turns (best first) costing at most
  // turn_ties_within times the fit on the subset, each a tie for the silhouette (a cup 116 degrees
  // off about its axis cost 0.39 mm, the truth 0.40, a turn 13 degrees off 0.42).
  int turn_ties = 3;
  double turn_ties_within = 1.3;
  double turn_margin = 0.05;
  double point_to_point = 0.01;
  double converged = 1e-4;
  // A fit also ends after this many trial steps in a row that did not lower its cost (its damping
  // grown 64x: it sits in the pairs' noise); 0 = never.
  int rejections = 3;
  int min_points = 60;
  double min_scale = 0.002;
  double weight_prior = 1e-8;
  double edge_jump = 0.02;
  double fit_cap = 0.01;
  // Metres: run the flip search only for a fit costing more (right fits cost 0.5-0.9 mm at 0.7 m,
  // flips of over 45 degrees 1.2 mm and more); 0 = always.
  double turns_when_cost_above = 0.0;
  // Tracking: the flip search only when the best fit costs more than this times the last frame's
  // (the fit from the last frame's pose undoes the network's flips); 0 = always.
  double turns_when_tracking_above = 1.3;
  // A fit that a step leaves turned within joined_deg of an earlier fit, its weights within
  // joined_weights, and costing more has joined that fit: it ends (it would crawl along the same
  // valley: 16 evaluations seen to close 0.3 % of the cost); joined_deg 0 = never.
  double joined_deg = 0.5;
  double joined_weights = 0.05;
  // Other poses fitting within this share of the chosen one's cost are returned as ties for the
  // silhouette to decide (a deep fold read as shallow and turned 43-49 degrees fitted the depth 18 %
  // better than the truth, among clutter 31-34 %).
  double tie_margin = 0.5;
};

constexpr double kSamePoseDeg = 10;  // fits turned at most this far apart are one pose (a flip is 90 degrees or more)

// The angle (degrees) of the rotation taking b to a (python: geometry.rotation_deg).
double rotation_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<float> weights;
};

struct Refinement {
  Pose pose;
  int points = 0;          // depth points it was fitted to
  double residual_m = 0;   // the cost of the pose returned (NaN when not evaluated)
  bool accepted = false;   // false: the start returned unchanged
  std::vector<Refinement> ties;  // other poses fitting about as well (tie_margin), each accepted
  int pairings = 0;        // times the depth points (or the flip search's subset) were paired: the cost
};

// Points on the prop's surface, each a fixed barycentric mix of one face's corners, so that they
// follow the blend shapes. `face` and `bary` (S of each) are given or drawn by
// make_surface_samples, draw for draw as the reference's SurfaceSamples.
struct SurfaceSamples {
  std::vector<int32_t> face;
  std::vector<Eigen::Vector3d> bary;
};
SurfaceSamples make_surface_samples(const PropModel& model, int count = 4000, uint64_t seed = 0);

class DepthRefiner {
 public:
  DepthRefiner(const PropModel& model, const Intrinsics& k, const RefineOptions& options, SurfaceSamples samples);

  // sections: CV_8U section index or 255; depth: CV_32F metres (0 = none). previous: the last frame's
  // accepted refinement when tracking (its pose starts a fit, decides ties and its cost gates the flip search).
  Refinement refine(const cv::Mat& sections, const cv::Mat& depth, const Pose& start,
                    const std::optional<Refinement>& previous) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace vrp
