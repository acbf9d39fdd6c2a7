#include "tracker/tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace vrp {
namespace {

using Clock = std::chrono::steady_clock;

double micros_since(Clock::time_point& lap) {
  const auto now = Clock::now();
  const double us = std::chrono::duration<double, std::micro>(now - lap).count();
  lap = now;
  return us;
}

constexpr double kUnrefinedConfidence = 0.5;  // a pose placed by depth but not fitted: neither trusted nor lost

}  // namespace

double confidence_from_residual(double residual_m, double fit_cap_m) {
  if (!std::isfinite(residual_m) || fit_cap_m <= 0) return 0;
  return std::clamp(1.0 - residual_m / fit_cap_m, 0.0, 1.0);
}

PropTracker::PropTracker(PropBundle bundle, const TrackerOptions& options)
    : bundle_(std::move(bundle)),
      k_(options.intrinsics),
      position_options_(options.position),
      edges_(mesh_edges(bundle_.model.faces)),
      fit_cap_m_(options.refine_options.fit_cap),
      segmenter_(bundle_, options.segment, options.intrinsics.fx),
      crop_maker_(bundle_),
      network_(bundle_, options.intrinsics, options.intra_op_threads) {
  if (options.refine)
    refiner_.emplace(bundle_.model, k_, options.refine_options, make_surface_samples(bundle_.model));
}

void PropTracker::reset() {
  segmenter_.reset();
  previous_.reset();
  result_ = PropResult{};
}

const PropResult& PropTracker::track(const ColourView& colour, const cv::Mat& depth) {
  auto lap = Clock::now();
  const auto start = lap;
  PropResult& r = result_;
  r = PropResult{};
  r.segmentation = segmenter_.segment(colour, depth);
  r.timings.segment_us = micros_since(lap);
  if (!r.segmentation.found) {
    previous_.reset();
    r.timings.total_us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    return r;
  }
  r.crop = crop_box(r.segmentation.centroid, bundle_.crop.side_for(r.segmentation.spread));
  const cv::Mat& flat = crop_maker_.network_input(colour, r.crop, segmenter_.lut());
  r.timings.crop_us = micros_since(lap);
  r.network = network_.run(flat, r.crop);
  r.timings.network_us = micros_since(lap);
  const Vertices cam_verts = bundle_.model.deformed(r.network.weights) * r.network.R.transpose();
  const cv::Mat mask = *r.segmentation.sections != kBackground;
  r.position = position_from_depth(cam_verts, bundle_.model.faces, edges_, k_, mask, r.segmentation.centroid, depth,
                                   position_options_);
  r.timings.position_us = micros_since(lap);
  r.residual_m = std::nan("");
  if (r.position) {
    Pose start_pose{r.network.R, *r.position, r.network.weights};
    r.pose = start_pose;
    r.tracked = true;
    r.confidence = kUnrefinedConfidence;
    if (refiner_) {
      const Refinement fit = refiner_->refine(*r.segmentation.sections, depth, start_pose, previous_);
      r.depth_points = fit.points;
      r.residual_m = fit.residual_m;
      r.refined = fit.accepted;
      if (fit.accepted) {
        r.pose = fit.pose;
        previous_ = fit.pose;
        r.confidence = confidence_from_residual(fit.residual_m, fit_cap_m_);
      } else {
        previous_.reset();
      }
    }
  } else {
    previous_.reset();
  }
  r.timings.refine_us = micros_since(lap);
  r.timings.total_us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  return r;
}

Tracker::Tracker(const TrackerOptions& options) : options_(options) {
  for (const std::string& folder : options.bundle_folders)
    props_.push_back(std::make_unique<PropTracker>(load_bundle(folder), options));
}

void Tracker::process(const ColourView& colour, const cv::Mat& depth) {
  for (auto& p : props_) p->track(colour, depth);
}

}  // namespace vrp
