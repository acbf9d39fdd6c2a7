// The tracker behind the C ABI: frames tracked in the caller's thread, or by a worker thread
// (async: a queue of one, the newest frame wins and the one it replaces is counted as dropped, so
// latency never accumulates when frames come faster than they are tracked); each frame's results
// kept as a snapshot that the get_* calls read, and published when the options give a publisher.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tracker/tracker.hpp"
#include "vrprop.h"

namespace vrp {

// One frame's results, copied out of the tracker so that a worker can go on with the next.
struct Snapshot {
  bool has_frame = false;
  uint64_t capture_time_ns = 0;
  std::vector<Published> published;
  std::vector<PropResult> results;   // segmentation.sections is not valid in a snapshot
  CameraPoseEstimate camera;
  WhiteBalanceEstimate white;
  double localisation_us = 0;
};

struct RuntimeCounts {
  uint64_t processed = 0, dropped = 0, publish_errors = 0, worker_errors = 0;
  std::string last_worker_error;
};

// The published state of prop `i` of a snapshot as the protocol's struct; the weights go into
// state->weights, which must hold the bundle's count.
void fill_prop_state(const Snapshot& s, size_t i, const PropBundle& bundle, vrp_prop_state* state);
// The camera's pose of a snapshot (LOST, last pose kept, when the board was not seen this frame).
vrp_camera_pose camera_pose_of(const Snapshot& s, const LocalisationOptions& o);

class Runtime {
 public:
  Runtime(const TrackerOptions& options, bool async, vrp_publisher* publisher);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Sync: tracks (and publishes) now. Async: copies the frame for the worker and returns.
  void submit(const ColourView& colour, const cv::Mat& depth_m, uint64_t capture_time_ns,
              const std::optional<Eigen::Isometry3d>& T_world_headset = std::nullopt);
  Snapshot snapshot() const;
  RuntimeCounts counts() const;
  // Only what does not change after create (bundles, intrinsics, options) may be read from here.
  const Tracker& tracker() const { return tracker_; }

 private:
  struct QueuedFrame {
    std::vector<uint8_t> colour;
    ColourView view;             // over `colour`
    cv::Mat depth_m;
    uint64_t capture_time_ns = 0;
    std::optional<Eigen::Isometry3d> T_world_headset;
  };
  void track(const ColourView& colour, const cv::Mat& depth_m, uint64_t capture_time_ns,
             const std::optional<Eigen::Isometry3d>& T_world_headset);
  void publish(const Snapshot& s);
  void run_worker();

  Tracker tracker_;
  vrp_publisher* publisher_;
  std::vector<vrp_prop_state> states_;        // publishing buffers, reused
  std::vector<std::vector<float>> weights_;
  std::vector<bool> live_;                    // each prop's liveliness token is declared
  mutable std::mutex mutex_;                  // guards everything below
  Snapshot snapshot_;
  RuntimeCounts counts_;
  std::optional<QueuedFrame> pending_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread worker_;                        // last: started once everything above exists
};

}  // namespace vrp
