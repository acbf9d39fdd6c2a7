#include "tracker/runtime.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <utility>

#include "core/errors.hpp"

namespace vrp {

namespace {

int32_t tracking_state(TemporalStateKind k) {
  return k == TemporalStateKind::kTracking ? VRP_TRACKING_TRACKING
         : k == TemporalStateKind::kPredicted ? VRP_TRACKING_PREDICTED
                                               : VRP_TRACKING_LOST;
}

}  // namespace

void fill_prop_state(const Snapshot& snap, size_t i, const PropBundle& bundle, vrp_prop_state* state) {
  const Published& out = snap.published[i];
  const TemporalState& s = out.state;
  const bool seen = s.state != TemporalStateKind::kLost;
  const uint32_t n = static_cast<uint32_t>(bundle.model.n_weights());
  std::snprintf(state->prop_id, sizeof state->prop_id, "%s", bundle.name.c_str());
  state->frame = out.world ? VRP_FRAME_WORLD : VRP_FRAME_CAMERA;
  state->tracking_state = tracking_state(s.state);
  state->sequence = 0;
  state->capture_time_ns = snap.capture_time_ns;
  state->publish_time_ns = 0;
  for (int k = 0; k < 3; ++k) state->position[k] = seen ? static_cast<float>(s.t[k]) : 0.0f;
  for (int k = 0; k < 4; ++k) state->orientation[k] = seen ? static_cast<float>(s.q[k]) : (k == 3 ? 1.0f : 0.0f);
  state->confidence = seen ? static_cast<float>(s.confidence) : 0.0f;
  state->weight_count = n;
  for (uint32_t k = 0; k < n; ++k) state->weights[k] = seen && k < s.weights.size() ? s.weights[k] : 0.0f;
}

vrp_camera_pose camera_pose_of(const Snapshot& s, const LocalisationOptions& o) {
  const CameraPoseEstimate& e = s.camera;
  vrp_camera_pose p{};
  p.size = sizeof p;
  p.tracking_state = e.found ? VRP_TRACKING_TRACKING : VRP_TRACKING_LOST;
  p.capture_time_ns = s.capture_time_ns;
  const Eigen::Isometry3d T = e.T_world_camera.value_or(Eigen::Isometry3d::Identity());
  const Eigen::Vector4d q = quaternion_of(T.linear());
  for (int i = 0; i < 3; ++i) p.position[i] = static_cast<float>(T.translation()[i]);
  for (int i = 0; i < 4; ++i) p.orientation[i] = static_cast<float>(q[i]);
  if (!e.found) p.confidence = 0.0f;
  else if (e.source == CameraPoseSource::headset) p.confidence = 1.0f;  // the headset's tracking is taken as it is
  else p.confidence = static_cast<float>(std::max(0.0, 1.0 - e.reprojection_px / o.max_reprojection_px));
  return p;
}

Runtime::Runtime(const TrackerOptions& options, bool async, vrp_publisher* publisher)
    : tracker_(options), publisher_(publisher) {
  states_.resize(tracker_.prop_count());
  snapshot_.published.resize(tracker_.prop_count());   // before any frame: every prop lost
  snapshot_.results.resize(tracker_.prop_count());
  for (size_t i = 0; i < tracker_.prop_count(); ++i) weights_.emplace_back(tracker_.prop(i).bundle().model.n_weights());
  live_.assign(tracker_.prop_count(), false);
  if (publisher_)
    for (size_t i = 0; i < tracker_.prop_count(); ++i) {
      const char* id = tracker_.prop(i).bundle().name.c_str();
      // Declared for publishing, not yet live: nothing is tracked before the first frame.
      if (vrp_publisher_declare_prop(publisher_, id) != VRP_OK || vrp_publisher_set_prop_live(publisher_, id, 0) != VRP_OK)
        throw Error(VRP_ERROR_TRANSPORT, std::string("declaring the props on the publisher: ") + vrp_last_error());
    }
  if (async) worker_ = std::thread([this] { run_worker(); });
}

Runtime::~Runtime() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void Runtime::submit(const ColourView& colour, const cv::Mat& depth_m, uint64_t capture_time_ns,
                     const std::optional<Eigen::Isometry3d>& T_world_headset) {
  if (!worker_.joinable()) {
    track(colour, depth_m, capture_time_ns, T_world_headset);
    return;
  }
  QueuedFrame f;
  const size_t row = static_cast<size_t>(colour.width) * static_cast<size_t>(colour.channels);
  f.colour.resize(row * static_cast<size_t>(colour.height));
  for (int v = 0; v < colour.height; ++v)
    std::memcpy(f.colour.data() + row * static_cast<size_t>(v), colour.data + colour.stride * static_cast<size_t>(v), row);
  f.view = colour;
  f.view.stride = row;
  depth_m.copyTo(f.depth_m);
  f.capture_time_ns = capture_time_ns;
  f.T_world_headset = T_world_headset;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_) ++counts_.dropped;  // never tracked: a newer frame came first
    pending_ = std::move(f);
  }
  wake_.notify_one();
}

void Runtime::track(const ColourView& colour, const cv::Mat& depth_m, uint64_t capture_time_ns,
                    const std::optional<Eigen::Isometry3d>& T_world_headset) {
  tracker_.process(colour, depth_m, static_cast<double>(capture_time_ns) * 1e-9, T_world_headset);
  Snapshot s;
  s.has_frame = true;
  s.capture_time_ns = capture_time_ns;
  for (size_t i = 0; i < tracker_.prop_count(); ++i) {
    s.published.push_back(tracker_.published(i));
    s.results.push_back(tracker_.prop(i).last());
  }
  s.camera = tracker_.camera();
  s.white = tracker_.white();
  s.localisation_us = tracker_.localisation_us();
  if (publisher_) publish(s);
  std::lock_guard<std::mutex> lock(mutex_);
  snapshot_ = std::move(s);
  ++counts_.processed;
}

void Runtime::publish(const Snapshot& s) {
  bool failed = false;
  for (size_t i = 0; i < states_.size(); ++i) {
    states_[i] = vrp_prop_state{};
    states_[i].size = sizeof(vrp_prop_state);
    states_[i].weights = weights_[i].data();
    states_[i].weight_capacity = static_cast<uint32_t>(weights_[i].size());
    fill_prop_state(s, i, tracker_.prop(i).bundle(), &states_[i]);
  }
  failed |= vrp_publisher_publish(publisher_, states_.data(), static_cast<uint32_t>(states_.size())) != VRP_OK;
  for (size_t i = 0; i < states_.size(); ++i) {  // liveliness follows tracking: live while tracked or predicted
    const bool live = states_[i].tracking_state != VRP_TRACKING_LOST;
    if (live == live_[i]) continue;
    failed |= vrp_publisher_set_prop_live(publisher_, states_[i].prop_id, live ? 1 : 0) != VRP_OK;
    live_[i] = live;
  }
  if (tracker_.has_camera_pose()) {
    const vrp_camera_pose pose = camera_pose_of(s, tracker_.options().localisation);
    failed |= vrp_publisher_publish_camera_pose(publisher_, &pose) != VRP_OK;
  }
  if (failed) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counts_.publish_errors;
  }
}

void Runtime::run_worker() {
  for (;;) {
    QueuedFrame f;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || pending_.has_value(); });
      if (stopping_) return;
      f = std::move(*pending_);
      pending_.reset();
    }
    f.view.data = f.colour.data();
    try {
      track(f.view, f.depth_m, f.capture_time_ns, f.T_world_headset);
    } catch (const std::exception& e) {  // nothing leaves the worker: counted, and the next frame goes on
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.worker_errors;
      counts_.last_worker_error = e.what();
    }
  }
}

Snapshot Runtime::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshot_;
}

RuntimeCounts Runtime::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

}  // namespace vrp
