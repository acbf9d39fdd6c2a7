// The tracker's C ABI (vrprop.h): argument and frame checks, then vrp::Runtime (the tracker, run
// in the caller's thread or a worker, its results as snapshots, publishing).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <Eigen/Geometry>

#include "core/abi_checks.hpp"
#include "core/errors.hpp"
#include "protocol/codec.hpp"
#include "tracker/runtime.hpp"
#include "vrprop.h"

struct vrp_tracker {
  vrp_tracker(const vrp::TrackerOptions& o, bool async, vrp_publisher* publisher) : runtime(o, async, publisher) {}
  vrp::Runtime runtime;
  cv::Mat depth_m;            // the frame's depth in metres, reused
  uint64_t bad_frames = 0;    // counted in the caller's thread
};

namespace {

// The D435's colour camera at 848x480, as the synthetic data and the bundled models assume.
constexpr vrp_intrinsics kD435Intrinsics{622.084, 622.154, 426.034, 245.07, 848, 480};
constexpr float kDefaultFlipCostM = 0.0f;  // 0: the flip search on every frame, as the reference

constexpr size_t kOptionsV1 = VRP_FIRST_VERSION_SIZE(vrp_tracker_options, roi_pad);
constexpr size_t kFrameV1 = VRP_FIRST_VERSION_SIZE(vrp_rgbd_frame, capture_time_ns);
constexpr size_t kTimingsV1 = VRP_FIRST_VERSION_SIZE(vrp_tracker_timings, total_us);
constexpr size_t kDetectionV1 = VRP_FIRST_VERSION_SIZE(vrp_prop_detection, depth_points);
constexpr size_t kPropStateV1 = VRP_FIRST_VERSION_SIZE(vrp_prop_state, weight_count);
constexpr size_t kBoardV1 = VRP_FIRST_VERSION_SIZE(vrp_board_options, max_reprojection_px);
constexpr size_t kCameraPoseV1 = VRP_FIRST_VERSION_SIZE(vrp_camera_pose, confidence);
constexpr size_t kLocalisationV1 = VRP_FIRST_VERSION_SIZE(vrp_localisation_info, localisation_us);
constexpr size_t kCountsV1 = VRP_FIRST_VERSION_SIZE(vrp_tracker_counts, worker_errors);
constexpr uint32_t kMaxSmoothingWindow = 64;  // two seconds at 30 fps: beyond any smoothing worth its lag
constexpr uint32_t kMaxPredictFrames = 600;   // twenty seconds at 30 fps of a held pose is already stale
constexpr uint32_t kMaxBoardMarkers = 1024;  // the largest predefined dictionary holds 2320; no printed board nears 1024

void tracker_defaults(vrp_tracker_options* o) {
  *o = vrp_tracker_options{};
  o->size = sizeof(vrp_tracker_options);
  o->api_version = VRP_API_VERSION;
  o->intrinsics = kD435Intrinsics;
  o->intra_op_threads = 1;
  o->refine = 1;
  o->refine_flip_search = 1;
  o->refine_flip_cost_m = kDefaultFlipCostM;
  o->roi_margin = 0.5f;
  o->roi_pad = 8;
  const vrp::TemporalOptions temporal;
  o->smoothing_window = static_cast<uint32_t>(temporal.window);
  o->one_euro = temporal.one_euro ? 1 : 0;
  o->one_euro_min_cutoff_hz = static_cast<float>(temporal.min_cutoff_hz);
  o->one_euro_beta = static_cast<float>(temporal.beta);
  o->one_euro_derivative_cutoff_hz = static_cast<float>(temporal.derivative_cutoff_hz);
  o->predict_frames = static_cast<uint32_t>(temporal.predict_frames);
  o->headset_to_camera = vrp_pose{{0, 0, 0}, {0, 0, 0, 1}};
  o->prop_threads = 1;
}

void board_defaults(vrp_board_options* o) {
  const vrp::BoardSpec board;
  const vrp::LocalisationOptions localisation;
  *o = vrp_board_options{};
  o->size = sizeof(vrp_board_options);
  o->dictionary = vrp::kDefaultDictionary;
  o->markers_x = static_cast<uint32_t>(board.markers_x);
  o->markers_y = static_cast<uint32_t>(board.markers_y);
  o->marker_length_m = static_cast<float>(board.marker_length_m);
  o->marker_separation_m = static_cast<float>(board.marker_separation_m);
  o->first_marker_id = static_cast<uint32_t>(board.first_marker_id);
  o->min_markers = static_cast<uint32_t>(localisation.min_markers);
  o->max_reprojection_px = static_cast<float>(localisation.max_reprojection_px);
  o->white_balance = vrp::TrackerOptions{}.white_balance ? 1 : 0;
}

// A vrp_pose as a rigid transform; names `what` when it is not finite or its quaternion not unit.
Eigen::Isometry3d pose_of(const vrp_pose& p, const std::string& what, vrp_status status) {
  for (float x : p.position)
    if (!std::isfinite(x)) throw vrp::Error(status, what + ".position is not finite");
  double norm2 = 0;
  for (float x : p.orientation) {
    if (!std::isfinite(x)) throw vrp::Error(status, what + ".orientation is not finite");
    norm2 += static_cast<double>(x) * x;
  }
  if (std::abs(std::sqrt(norm2) - 1.0) > vrp::protocol::kQuaternionTolerance)  // the protocol's rule (protocol/README.md §5)
    throw vrp::Error(status, what + ".orientation is not a unit quaternion (norm " + std::to_string(std::sqrt(norm2)) + ")");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.orientation[3], p.orientation[0], p.orientation[1], p.orientation[2]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]);
  return T;
}

[[noreturn]] void bad_frame(const std::string& why) { throw vrp::Error(VRP_ERROR_BAD_FRAME, why); }

void board_to_internal(const vrp_board_options& given, vrp::TrackerOptions& t) {
  const vrp_board_options b = vrp::read_versioned(&given, kBoardV1, "vrp_board_options", board_defaults);
  if (b.markers_x == 0 || b.markers_y == 0 || b.markers_x > kMaxBoardMarkers || b.markers_y > kMaxBoardMarkers ||
      b.markers_x * b.markers_y > kMaxBoardMarkers)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_board_options: markers_x and markers_y must be >= 1, at most " +
                                                     std::to_string(kMaxBoardMarkers) + " markers in all");
  if (!(b.marker_length_m > 0 && b.marker_length_m < 10) || !(b.marker_separation_m >= 0 && b.marker_separation_m < 10))
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_board_options: marker_length_m must be in (0, 10), marker_separation_m in [0, 10)");
  if (b.min_markers == 0 || !(b.max_reprojection_px > 0 && std::isfinite(b.max_reprojection_px)))
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_board_options: min_markers must be >= 1, max_reprojection_px a positive number");
  vrp::BoardSpec spec;
  spec.dictionary = vrp::require(b.dictionary, "vrp_board_options.dictionary");
  spec.markers_x = static_cast<int>(b.markers_x), spec.markers_y = static_cast<int>(b.markers_y);
  spec.marker_length_m = b.marker_length_m, spec.marker_separation_m = b.marker_separation_m;
  spec.first_marker_id = static_cast<int>(b.first_marker_id);
  t.board = spec;
  t.localisation.min_markers = static_cast<int>(b.min_markers);
  t.localisation.max_reprojection_px = b.max_reprojection_px;
  t.white_balance = b.white_balance != 0;
}

vrp::TrackerOptions to_internal(const vrp_tracker_options& o) {
  if (vrp_check_api_version(o.api_version) != VRP_OK) throw vrp::Error(VRP_ERROR_VERSION_MISMATCH, vrp_last_error());
  const vrp_intrinsics& k = o.intrinsics;
  if (!(k.fx > 0 && k.fy > 0 && std::isfinite(k.cx) && std::isfinite(k.cy)) || k.width == 0 || k.height == 0 ||
      k.width > 16384 || k.height > 16384)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.intrinsics: fx, fy must be positive, cx, cy finite, "
                                                 "width and height 1-16384");
  if (o.bundle_count == 0 || o.bundle_paths == nullptr)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.bundle_paths: at least one prop bundle folder");
  if (o.intra_op_threads == 0 || o.intra_op_threads > 64)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.intra_op_threads: 1-64");
  if (o.prop_threads == 0 || o.prop_threads > 64)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.prop_threads: 1-64");
  if (!(o.roi_margin >= 0 && o.roi_margin <= 10) || !(o.refine_flip_cost_m >= 0))
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options: roi_margin 0-10, refine_flip_cost_m >= 0");
  vrp::TrackerOptions t;
  t.intrinsics = {k.fx, k.fy, k.cx, k.cy, static_cast<int>(k.width), static_cast<int>(k.height)};
  for (uint32_t i = 0; i < o.bundle_count; ++i)
    t.bundle_folders.push_back(vrp::require(o.bundle_paths[i], "vrp_tracker_options.bundle_paths[i]"));
  t.intra_op_threads = static_cast<int>(o.intra_op_threads);
  t.prop_threads = static_cast<int>(o.prop_threads);
  t.refine = o.refine != 0;
  t.refine_options.turns = o.refine_flip_search != 0;
  t.refine_options.turns_when_cost_above = o.refine_flip_cost_m;
  t.segment.roi_margin = o.roi_margin;
  t.segment.roi_pad = static_cast<int>(o.roi_pad);
  if (o.board != nullptr) board_to_internal(*o.board, t);
  if (o.smoothing_window == 0 || o.smoothing_window > kMaxSmoothingWindow)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.smoothing_window: 1-" + std::to_string(kMaxSmoothingWindow));
  if (o.one_euro && !(o.one_euro_min_cutoff_hz > 0 && o.one_euro_beta >= 0 && o.one_euro_derivative_cutoff_hz > 0))
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options: one_euro_min_cutoff_hz and one_euro_derivative_cutoff_hz "
                                                 "must be positive, one_euro_beta >= 0");
  if (o.predict_frames > kMaxPredictFrames)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "vrp_tracker_options.predict_frames: at most " + std::to_string(kMaxPredictFrames));
  t.temporal.window = static_cast<int>(o.smoothing_window);
  t.temporal.one_euro = o.one_euro != 0;
  t.temporal.min_cutoff_hz = o.one_euro_min_cutoff_hz;
  t.temporal.beta = o.one_euro_beta;
  t.temporal.derivative_cutoff_hz = o.one_euro_derivative_cutoff_hz;
  t.temporal.predict_frames = static_cast<int>(o.predict_frames);
  t.T_headset_camera = pose_of(o.headset_to_camera, "vrp_tracker_options.headset_to_camera", VRP_ERROR_INVALID_ARGUMENT);
  return t;
}

vrp::ColourView colour_view(const vrp_rgbd_frame& f) {
  vrp::ColourView c;
  switch (f.color_format) {
    case VRP_PIXEL_RGB8: c.channels = 3, c.red = 0, c.green = 1, c.blue = 2; break;
    case VRP_PIXEL_BGR8: c.channels = 3, c.red = 2, c.green = 1, c.blue = 0; break;
    case VRP_PIXEL_RGBA8: c.channels = 4, c.red = 0, c.green = 1, c.blue = 2; break;
    case VRP_PIXEL_BGRA8: c.channels = 4, c.red = 2, c.green = 1, c.blue = 0; break;
    default: bad_frame("color_format " + std::to_string(f.color_format) + " is not a vrp_pixel_format");
  }
  const size_t row = static_cast<size_t>(f.width) * static_cast<size_t>(c.channels);
  c.stride = f.color_stride ? f.color_stride : row;
  if (c.stride < row) bad_frame("color_stride " + std::to_string(f.color_stride) + " is smaller than a row (" + std::to_string(row) + " bytes)");
  c.data = static_cast<const uint8_t*>(f.color);
  c.width = static_cast<int>(f.width), c.height = static_cast<int>(f.height);
  return c;
}

// The frame's depth as float32 metres; every unusable value (0, negative, NaN, infinite) becomes 0.
void depth_metres(const vrp_rgbd_frame& f, cv::Mat& out) {
  const size_t item = f.depth_format == VRP_DEPTH_U16 ? 2 : f.depth_format == VRP_DEPTH_F32 ? 4 : 0;
  if (item == 0) bad_frame("depth_format " + std::to_string(f.depth_format) + " is not a vrp_depth_format");
  const size_t row = static_cast<size_t>(f.width) * item, stride = f.depth_stride ? f.depth_stride : row;
  if (stride < row) bad_frame("depth_stride " + std::to_string(f.depth_stride) + " is smaller than a row (" + std::to_string(row) + " bytes)");
  if (f.depth_format == VRP_DEPTH_U16 && !(f.depth_scale > 0 && std::isfinite(f.depth_scale)))
    bad_frame("depth_scale must be a positive number of metres per unit for VRP_DEPTH_U16");
  out.create(static_cast<int>(f.height), static_cast<int>(f.width), CV_32F);
  const auto* base = static_cast<const uint8_t*>(f.depth);
  for (int v = 0; v < out.rows; ++v) {
    const uint8_t* in = base + static_cast<size_t>(v) * stride;
    float* o = out.ptr<float>(v);
    for (int u = 0; u < out.cols; ++u) {
      float d;
      if (f.depth_format == VRP_DEPTH_U16) {
        uint16_t raw;
        std::memcpy(&raw, in + 2 * static_cast<size_t>(u), 2);
        d = static_cast<float>(raw) * f.depth_scale;
      } else {
        std::memcpy(&d, in + 4 * static_cast<size_t>(u), 4);
      }
      o[u] = std::isfinite(d) && d > 0 ? d : 0.0f;
    }
  }
}

size_t checked_prop(vrp_tracker* t, uint32_t index) {
  vrp::require(t, "tracker");
  const size_t n = t->runtime.tracker().prop_count();
  if (index >= n)
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "prop_index " + std::to_string(index) + ": the tracker has " +
                                                     std::to_string(n) + " props");
  return index;
}

void require_board(vrp_tracker* t) {
  vrp::require(t, "tracker");
  if (!t->runtime.tracker().has_board())
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "the tracker has no board (vrp_tracker_options.board was NULL)");
}

void require_camera_pose(vrp_tracker* t) {
  vrp::require(t, "tracker");
  if (!t->runtime.tracker().has_camera_pose())
    throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "the tracker has no board (vrp_tracker_options.board was NULL) and no frame "
                                                 "carried a headset_pose");
}

void frame_defaults(vrp_rgbd_frame* f) { *f = vrp_rgbd_frame{}; }

}  // namespace

extern "C" {

int32_t vrp_board_options_init(vrp_board_options* o, uint32_t size) {
  return vrp::guard("vrp_board_options_init", [&] { vrp::init_versioned(o, size, kBoardV1, "vrp_board_options", board_defaults); });
}

int32_t vrp_tracker_options_init(vrp_tracker_options* o, uint32_t size) {
  return vrp::guard("vrp_tracker_options_init", [&] { vrp::init_versioned(o, size, kOptionsV1, "vrp_tracker_options", tracker_defaults); });
}

int32_t vrp_tracker_create(const vrp_tracker_options* options, vrp_tracker** tracker) {
  return vrp::guard("vrp_tracker_create", [&] {
    vrp::require(tracker, "tracker");
    *tracker = nullptr;
    const vrp_tracker_options o = vrp::read_versioned(options, kOptionsV1, "vrp_tracker_options", tracker_defaults);
    *tracker = new vrp_tracker(to_internal(o), o.async_mode != 0, o.publisher);
  });
}

int32_t vrp_tracker_destroy(vrp_tracker* tracker) {
  return vrp::guard("vrp_tracker_destroy", [&] { delete tracker; });
}

int32_t vrp_tracker_process_frame(vrp_tracker* tracker, const vrp_rgbd_frame* frame) {
  const int32_t status = vrp::guard("vrp_tracker_process_frame", [&] {
    vrp::require(tracker, "tracker");
    const vrp_rgbd_frame f = vrp::read_versioned(frame, kFrameV1, "vrp_rgbd_frame", frame_defaults);
    frame = &f;
    std::optional<Eigen::Isometry3d> T_world_headset;
    if (f.headset_pose != nullptr) T_world_headset = pose_of(*f.headset_pose, "headset_pose", VRP_ERROR_BAD_FRAME);
    const vrp::Intrinsics& k = tracker->runtime.tracker().intrinsics();
    if (static_cast<int>(frame->width) != k.width || static_cast<int>(frame->height) != k.height)
      bad_frame("frame is " + std::to_string(frame->width) + "x" + std::to_string(frame->height) +
                ", the tracker's intrinsics are " + std::to_string(k.width) + "x" + std::to_string(k.height));
    if (frame->color == nullptr) bad_frame("color is NULL");
    if (frame->depth == nullptr) bad_frame("depth is NULL");
    const vrp::ColourView colour = colour_view(*frame);
    depth_metres(*frame, tracker->depth_m);
    tracker->runtime.submit(colour, tracker->depth_m, frame->capture_time_ns, T_world_headset);
  });
  if (status == VRP_ERROR_BAD_FRAME && tracker != nullptr) ++tracker->bad_frames;
  return status;
}

int32_t vrp_tracker_prop_count(vrp_tracker* tracker, uint32_t* count) {
  return vrp::guard("vrp_tracker_prop_count", [&] {
    vrp::require(tracker, "tracker");
    *vrp::require(count, "count") = static_cast<uint32_t>(tracker->runtime.tracker().prop_count());
  });
}

int32_t vrp_tracker_get_result(vrp_tracker* tracker, uint32_t prop_index, vrp_prop_state* state) {
  return vrp::guard("vrp_tracker_get_result", [&] {
    const size_t i = checked_prop(tracker, prop_index);
    vrp::require(state, "state");
    vrp::require_size(state->size, kPropStateV1, "vrp_prop_state");
    const vrp::PropBundle& bundle = tracker->runtime.tracker().prop_bundle(i);
    const uint32_t n = static_cast<uint32_t>(bundle.model.n_weights());
    if (n > 0 && (state->weights == nullptr || state->weight_capacity < n)) {
      state->weight_count = n;
      throw vrp::Error(VRP_ERROR_BUFFER_TOO_SMALL, "the prop has " + std::to_string(n) + " weights; weight_capacity is " +
                                                       std::to_string(state->weight_capacity));
    }
    vrp::fill_prop_state(tracker->runtime.snapshot(), i, bundle, state);
  });
}

int32_t vrp_tracker_get_timings(vrp_tracker* tracker, uint32_t prop_index, vrp_tracker_timings* timings) {
  return vrp::guard("vrp_tracker_get_timings", [&] {
    const size_t i = checked_prop(tracker, prop_index);
    const vrp::StageTimings s = tracker->runtime.snapshot().results[i].timings;
    vrp_tracker_timings t{sizeof(vrp_tracker_timings), float(s.segment_us), float(s.crop_us), float(s.network_us),
                          float(s.position_us), float(s.refine_us), float(s.total_us), float(s.agreement_us)};
    vrp::write_versioned(timings, t, kTimingsV1, "vrp_tracker_timings");
  });
}

int32_t vrp_tracker_get_detection(vrp_tracker* tracker, uint32_t prop_index, vrp_prop_detection* detection) {
  return vrp::guard("vrp_tracker_get_detection", [&] {
    const vrp::PropResult r = tracker->runtime.snapshot().results[checked_prop(tracker, prop_index)];
    vrp_prop_detection d{};
    d.size = sizeof d;
    d.segmented_pixels = static_cast<uint32_t>(r.segmentation.count);
    for (int i = 0; i < 4; ++i) d.bbox[i] = r.segmentation.count ? r.segmentation.bbox[static_cast<size_t>(i)] : 0;
    d.centroid[0] = static_cast<float>(r.segmentation.centroid[0]);
    d.centroid[1] = static_cast<float>(r.segmentation.centroid[1]);
    d.crop[0] = r.crop.u0, d.crop[1] = r.crop.v0, d.crop[2] = r.crop.side;
    d.refined = r.refined ? 1 : 0;
    d.residual_m = static_cast<float>(r.residual_m);
    d.depth_points = static_cast<uint32_t>(r.depth_points);
    d.candidates = static_cast<uint32_t>(r.candidates);
    vrp::write_versioned(detection, d, kDetectionV1, "vrp_prop_detection");
  });
}

int32_t vrp_tracker_get_camera_pose(vrp_tracker* tracker, vrp_camera_pose* pose) {
  return vrp::guard("vrp_tracker_get_camera_pose", [&] {
    require_camera_pose(tracker);
    const vrp_camera_pose p = vrp::camera_pose_of(tracker->runtime.snapshot(), tracker->runtime.tracker().options().localisation);
    vrp::write_versioned(pose, p, kCameraPoseV1, "vrp_camera_pose");
  });
}

int32_t vrp_tracker_get_localisation(vrp_tracker* tracker, vrp_localisation_info* info) {
  return vrp::guard("vrp_tracker_get_localisation", [&] {
    require_board(tracker);
    const vrp::Snapshot s = tracker->runtime.snapshot();
    vrp_localisation_info i{sizeof(vrp_localisation_info), s.camera.found ? 1 : 0, static_cast<uint32_t>(s.camera.markers),
                            static_cast<float>(s.camera.reprojection_px), static_cast<float>(s.localisation_us),
                            {static_cast<float>(s.white.gains[0]), static_cast<float>(s.white.gains[1]), static_cast<float>(s.white.gains[2])},
                            static_cast<uint32_t>(s.white.samples)};
    vrp::write_versioned(info, i, kLocalisationV1, "vrp_localisation_info");
  });
}

int32_t vrp_tracker_get_counts(vrp_tracker* tracker, vrp_tracker_counts* counts) {
  return vrp::guard("vrp_tracker_get_counts", [&] {
    vrp::require(tracker, "tracker");
    const vrp::RuntimeCounts c = tracker->runtime.counts();
    vrp_tracker_counts out{sizeof(vrp_tracker_counts), c.processed, c.dropped, tracker->bad_frames, c.publish_errors,
                           c.worker_errors};
    vrp::write_versioned(counts, out, kCountsV1, "vrp_tracker_counts");
  });
}

int32_t vrp_tracker_bad_frames(vrp_tracker* tracker, uint64_t* count) {
  return vrp::guard("vrp_tracker_bad_frames", [&] {
    vrp::require(tracker, "tracker");
    *vrp::require(count, "count") = tracker->bad_frames;
  });
}

}  // extern "C"
