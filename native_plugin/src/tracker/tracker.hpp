// The tracker (python/vrprop/track/tracker.py): the stages assembled per prop, and the state
// carried between frames (the segmenter's ROIs, the last accepted refinement, the region followed).
// Per frame: segment -> per candidate region: crop -> network -> position -> refine -> agreement;
// the region choice keeps the candidate the fitted prop agrees with best. Between the searches of
// the whole frame only the region followed is fitted (a fit costs tens of milliseconds; a track
// gone wrong shows in its own agreement, which triggers the next search).
#pragma once

#include <deque>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "agreement/agreement.hpp"
#include "bundle/bundle.hpp"
#include "core/image.hpp"
#include "core/workers.hpp"
#include "crop/crop.hpp"
#include "localisation/localisation.hpp"
#include "white_balance/white_balance.hpp"
#include "network/network.hpp"
#include "position/position.hpp"
#include "refine/refine.hpp"
#include "segment/segment.hpp"
#include "temporal/temporal.hpp"

namespace vrp {

struct TrackerOptions {
  Intrinsics intrinsics;
  std::vector<std::string> bundle_folders;
  int intra_op_threads = 1;     // one core per prop: the budget is per core
  int prop_threads = 1;         // threads a frame's props are tracked on, the caller's included (each prop's
                                // results do not depend on it)
  bool refine = true;
  RefineOptions refine_options;
  SegmentOptions segment;
  PositionOptions position;
  int search_every = 10;       // frames: how often the whole frame is searched for a better region
  double search_below = 0.3;   // a frame agreeing less than this searches the whole frame next frame
  double trusted_above = 0.6;  // a search with a track held ends at a fit agreeing this well, the region followed
                               // fitted first (tracks on clutter agreed 0.33-0.48, props fitted right 0.6-0.95;
                               // eight more fits cost a pizza 1-4 s)
  double settled_above = 0.8;  // ... and an acquisition at one agreeing this well (a cup's first fit agreeing 0.6
                               // was a worse fit of it than the next region's, 0.94)
  double lost_below = 0.15;    // no candidate agrees this well: the prop is lost (no pose explains the region)
  double acquire_above = 0.3;  // a track starts, or moves to another region, only on a fit agreeing this well
                               // (loose fits to clutter of the prop's colours agree 0.15-0.25)
  int wider = 5;               // regions per depth step a wider search adds (beyond the region options' candidates)
  double wider_below = 0.6;    // ... when no track is held and no candidate agrees this well, and takes one of those
                               // only on a fit agreeing this well (props fitted right agree 0.6-0.95, loose fits to
                               // clutter up to 0.5; a pizza seen from below ranked below blocks showing two)
  int trims = 2;               // refits of a region trimmed to the fitted prop's surroundings, at most
  double trim_share = 0.1;     // a region is trimmed when more than this share of it lies beyond those surroundings
  double tie_agreement = 0.15; // a tie of the refinement's replaces its choice only when agreeing this much better
                               // (a box seen face-on, one face filling the view: its half turn about that face
                               // agreed 0.075 better; the pizza's right fold 0.29)
  double keep_agreement = 0.0; // ... but a tie continuing the track, when the choice turned away from the last frame's
                               // pose, when agreeing this much better (a cup fitted 13 degrees off agreed 0.91, the
                               // depth's choice the next frame 100 degrees off 0.80)
  std::optional<BoardSpec> board;  // the ArUco board that gives the world frame; none: camera frame only
  LocalisationOptions localisation;
  bool white_balance = true;   // with a board: its white paper makes the colours neutral before segmentation
  Eigen::Isometry3d T_headset_camera = Eigen::Isometry3d::Identity();  // for frames that carry the headset's pose
  TemporalOptions temporal;
};

// Microseconds each stage took on the last frame.
struct StageTimings {
  double segment_us = 0, crop_us = 0, network_us = 0, position_us = 0, refine_us = 0, agreement_us = 0, total_us = 0;
};

struct PropResult {
  bool tracked = false;            // a pose was measured this frame and explains the region (see lost_below)
  Pose pose;                       // camera frame: the refinement's, else the network's placed by depth
  double confidence = 0;           // the agreement of the pose with its region (agreement/), 0 when lost
  int candidates = 0;              // regions fitted this frame
  bool refined = false;            // the refinement accepted a fit
  double residual_m = 0;           // the refinement's cost (NaN without one)
  int depth_points = 0;
  Segmentation segmentation;       // count, centroid, spread, bbox (sections valid until the next frame)
  CropBox crop;
  NetworkOutput network;
  std::optional<Eigen::Vector3d> position;   // position from depth (before refinement)
  StageTimings timings;            // summed over the candidates
};

class PropTracker {
 public:
  PropTracker(PropBundle bundle, const TrackerOptions& options);
  const PropResult& track(const ColourView& colour, const cv::Mat& depth);
  const PropBundle& bundle() const { return bundle_; }
  const PropResult& last() const { return result_; }
  void reset();

 private:
  // The prop fitted to a candidate region (tracker.py: Tracker._fit_trimmed): trimmed to the
  // fitted prop's surroundings and fitted again while that agrees better; while tracking, then the
  // fit to the region trimmed to the last frame's fitted prop's surroundings, if that agrees better
  // still. The result's segmentation is the region it was fitted to at last, its timings summed
  // over the fits; `near`: the fitted prop's surroundings.
  PropResult fit_trimmed(const ColourView& colour, const cv::Mat& depth, const Segmentation& seg, Refinement* refinement,
                         cv::Mat* near);
  // `from` trimmed to `near` (kept in trimmed_), or nothing when that clears at most trim_share of it
  // (or all of it) (tracker.py: Tracker._trimmed).
  std::optional<Segmentation> trimmed(const Segmentation& from, const cv::Mat& near);
  // The prop fitted to one region: crop, network, position, refinement, agreement with `judged_on`
  // (a section map; null: the region itself); `near`: the fitted prop's surroundings
  // (agreement/near_silhouette), empty without a pose.
  PropResult fit(const ColourView& colour, const cv::Mat& depth, const Segmentation& seg, Refinement* refinement,
                 cv::Mat* near, const cv::Mat* judged_on = nullptr);
  // python: Tracker._agreement. How well the prop posed as `pose` (its fit's residual, if refined)
  // agrees with the region `judge`, its silhouette's pixels hidden by something nearer in `depth`
  // not counted; `drawn`: the sections the pose shows, every drawn pixel inside `drawn_box`.
  double agreement_of(const Pose& pose, std::optional<double> residual_m, const cv::Mat& judge, const cv::Mat& depth,
                      cv::Mat& drawn, cv::Rect& drawn_box) const;
  // The refinement's ties (poses the depth cannot tell apart): the one agreeing with `judge` best,
  // if over tie_margin better than `r`, replaces it in `r`, `refinement`, `drawn` and `drawn_box`.
  void take_agreeing_tie(const cv::Mat& judge, const cv::Mat& depth, PropResult& r, Refinement& refinement,
                         cv::Mat& drawn, cv::Rect& drawn_box) const;
  // python: Tracker._tie_margin. How much better than the refinement's choice a tie turned `tie`
  // must agree to replace it: keep_agreement for a tie continuing the track when the choice
  // `turned_away` from it (the depth alone turned it), else tie_agreement.
  double tie_margin(bool turned_away, const Eigen::Matrix3d& tie) const;
  // The candidate the track is on: the one overlapping last frame's region most (intersection over
  // union; a region merged with clutter holds all of the track's pixels too); -1 if none.
  int incumbent(const std::vector<Segmentation>& candidates) const;
  // python: Tracker._region_followed. The region followed as a frame between searches segments it
  // (of the ROIs' candidates, the incumbent), its pixels kept in trimmed_; nothing without one. A
  // search adds it unless one of its candidates is that region (same_region): classified over the
  // whole frame among clutter, the prop can merge with blocks into regions ranked below them.
  std::optional<Segmentation> region_followed(const ColourView& colour, const cv::Mat& depth);
  // Whether one of `found` overlaps `region` by more than same_region (intersection over union).
  bool among(const Segmentation& region, const std::vector<Segmentation>& found) const;

  PropBundle bundle_;
  Intrinsics k_;
  PositionOptions position_options_;
  MeshEdges edges_;   // the mesh's edges, listed once for the silhouettes
  std::vector<uint8_t> face_sections_;
  double fit_cap_m_;
  double switch_margin_;
  double same_region_;
  int search_every_;
  double search_below_;
  double trusted_above_;
  double settled_above_;
  double lost_below_;
  double acquire_above_;
  int wider_;
  double wider_below_;
  int trims_;
  double trim_share_;
  double tie_agreement_;
  double keep_agreement_;
  Segmenter segmenter_;
  CropMaker crop_maker_;
  Network network_;
  std::optional<DepthRefiner> refiner_;
  std::optional<Refinement> previous_;  // the last frame's accepted refinement: a start, the tie-breaker, the flip gate
  cv::Mat previous_near_;  // with it, the surroundings of the prop fitted last frame (empty without)
  std::deque<cv::Mat> trimmed_;  // this frame's trimmed regions (a deque: growing keeps them in place)
  std::optional<std::array<int, 4>> region_box_;  // u0, v0, u1, v1 of the region followed last frame
  cv::Mat region_mask_;  // with it, that region (CV_8U, nonzero inside) and its pixel count
  int region_count_ = 0;
  int since_search_ = 0;
  bool search_next_ = true;
  PropResult result_;
};

// What is published for a prop: the temporal stage's state, in the world frame when the camera's
// pose is known (the prop's measured pose composed with it before smoothing, so a moving head does
// not smear into the prop's motion), else in the camera frame.
struct Published {
  TemporalState state;
  bool world = false;
};

// The whole frame: the camera's pose (from the headset's pose when the frame carries one, else from
// the board when there is one), then every prop of the options, in order, each measured, then
// smoothed and held by the temporal stage.
class Tracker {
 public:
  explicit Tracker(const TrackerOptions& options);
  // depth: CV_32F metres (0 = none); time_s: the capture time (the One-Euro filter's clock);
  // T_world_headset: the headset's pose at capture, when known.
  void process(const ColourView& colour, const cv::Mat& depth, double time_s = 0,
               const std::optional<Eigen::Isometry3d>& T_world_headset = std::nullopt);
  const Published& published(size_t i) const { return published_[i]; }
  size_t prop_count() const { return props_.size(); }
  PropTracker& prop(size_t i) { return *props_[i]; }
  const PropBundle& prop_bundle(size_t i) const { return props_[i]->bundle(); }
  const Intrinsics& intrinsics() const { return options_.intrinsics; }
  const TrackerOptions& options() const { return options_; }
  bool has_board() const { return localiser_.has_value(); }
  // A board, or a frame that carried a headset pose: the camera's pose is reported.
  bool has_camera_pose() const { return has_board() || headset_seen_; }
  const CameraPoseEstimate& camera() const { return camera_; }
  const WhiteBalanceEstimate& white() const { return white_; }
  double localisation_us() const { return localisation_us_; }

 private:
  // Prop i of this frame: tracked, its measurement in the world frame when the camera's pose is known,
  // and its published state.
  void track_prop(size_t i, const ColourView& colour, const cv::Mat& depth, double time_s);

  TrackerOptions options_;
  std::optional<Localiser> localiser_;
  std::optional<WhiteBalance> white_balance_;
  WhiteBalanceEstimate white_;
  std::vector<uint8_t> balanced_;  // the frame with the white balance applied, reused
  CameraPoseEstimate camera_;
  double localisation_us_ = 0;
  bool headset_seen_ = false;
  std::vector<std::unique_ptr<PropTracker>> props_;
  std::unique_ptr<Workers> workers_;  // the props of a frame tracked on prop_threads threads
  std::vector<Temporal> temporal_;
  std::vector<Published> published_;
};

}  // namespace vrp
