#include "tracker/tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "region/region.hpp"

namespace vrp {
namespace {

using Clock = std::chrono::steady_clock;

double micros_since(Clock::time_point& lap) {
  const auto now = Clock::now();
  const double us = std::chrono::duration<double, std::micro>(now - lap).count();
  lap = now;
  return us;
}

Vertices placed(const Vertices& verts, const Eigen::Vector3d& t) { return verts.rowwise() + t.transpose(); }

}  // namespace

PropTracker::PropTracker(PropBundle bundle, const TrackerOptions& options)
    : bundle_(std::move(bundle)),
      k_(options.intrinsics),
      position_options_(options.position),
      edges_(mesh_edges(bundle_.model.faces)),
      face_sections_(face_sections_of(bundle_.model)),
      fit_cap_m_(options.refine_options.fit_cap),
      switch_margin_(options.segment.region.switch_margin),
      same_region_(options.segment.region.same_region),
      search_every_(options.search_every),
      search_below_(options.search_below),
      trusted_above_(options.trusted_above),
      settled_above_(options.settled_above),
      lost_below_(options.lost_below),
      acquire_above_(options.acquire_above),
      wider_(options.wider),
      wider_below_(options.wider_below),
      trims_(options.trims),
      trim_share_(options.trim_share),
      tie_agreement_(options.tie_agreement),
      keep_agreement_(options.keep_agreement),
      segmenter_(bundle_, options.segment, options.intrinsics.fx,
                 std::array<double, 2>{options.intrinsics.cx, options.intrinsics.cy}),
      crop_maker_(bundle_),
      network_(bundle_, options.intrinsics, options.intra_op_threads) {
  if (options.refine)
    refiner_.emplace(bundle_.model, k_, options.refine_options, make_surface_samples(bundle_.model));
}

void PropTracker::reset() {
  segmenter_.reset();
  previous_.reset();
  previous_near_.release();
  region_box_.reset();
  since_search_ = 0;
  search_next_ = true;
  result_ = PropResult{};
}

PropResult PropTracker::fit_trimmed(const ColourView& colour, const cv::Mat& depth, const Segmentation& seg,
                                    Refinement* refinement, cv::Mat* near) {
  PropResult best = fit(colour, depth, seg, refinement, near);
  StageTimings summed = best.timings;
  // A refit of `region`, judged on the whole candidate, replaces the best if it agrees better.
  const auto refit = [&](const Segmentation& region) {
    Refinement refined;
    cv::Mat refit_near;
    PropResult q = fit(colour, depth, region, &refined, &refit_near, seg.sections);
    summed.crop_us += q.timings.crop_us, summed.network_us += q.timings.network_us;
    summed.position_us += q.timings.position_us, summed.refine_us += q.timings.refine_us;
    summed.agreement_us += q.timings.agreement_us;
    if (!(q.confidence > best.confidence)) return false;
    best = std::move(q), *refinement = std::move(refined), *near = std::move(refit_near);
    return true;
  };
  for (int round = 0; round < trims_ && !near->empty(); ++round) {
    const std::optional<Segmentation> region = trimmed(best.segmentation, *near);
    if (!region || !refit(*region)) break;
  }
  if (!previous_near_.empty())
    if (const std::optional<Segmentation> last = trimmed(seg, previous_near_)) refit(*last);
  best.timings = summed;
  return best;
}

std::optional<Segmentation> PropTracker::trimmed(const Segmentation& from, const cv::Mat& near) {
  trimmed_.emplace_back();
  trim(*from.sections, near, trimmed_.back());
  const Segmentation kept = segmenter_.segmentation(trimmed_.back(), from.bbox.data());
  if (from.count - kept.count <= trim_share_ * from.count || !kept.found) return std::nullopt;
  return kept;
}

PropResult PropTracker::fit(const ColourView& colour, const cv::Mat& depth, const Segmentation& seg,
                            Refinement* refinement, cv::Mat* near, const cv::Mat* judged_on) {
  auto lap = Clock::now();
  PropResult r;
  r.segmentation = seg;
  r.crop = crop_box(seg.centroid, bundle_.crop.side_for(seg.spread));
  const cv::Mat& flat = crop_maker_.network_input(colour, r.crop, segmenter_.lut());
  r.timings.crop_us = micros_since(lap);
  r.network = network_.run(flat, r.crop);
  r.timings.network_us = micros_since(lap);
  const Vertices cam_verts = bundle_.model.deformed(r.network.weights) * r.network.R.transpose();
  const cv::Mat mask = *seg.sections != kBackground;
  r.position = position_from_depth(cam_verts, bundle_.model.faces, edges_, k_, mask, seg.centroid, depth,
                                   position_options_);
  r.timings.position_us = micros_since(lap);
  r.residual_m = std::nan("");
  if (!r.position) return r;
  r.pose = Pose{r.network.R, *r.position, r.network.weights};
  r.tracked = true;
  if (refiner_) {
    *refinement = refiner_->refine(*seg.sections, depth, r.pose, previous_);
    r.depth_points = refinement->points;
    r.residual_m = refinement->residual_m;
    r.refined = refinement->accepted;
    if (refinement->accepted) r.pose = refinement->pose;
  }
  r.timings.refine_us = micros_since(lap);
  const cv::Mat& judge = judged_on ? *judged_on : *seg.sections;
  const std::optional<double> residual = r.refined ? std::optional<double>(r.residual_m) : std::nullopt;
  cv::Mat drawn;
  cv::Rect drawn_box;
  r.confidence = agreement_of(r.pose, residual, judge, depth, drawn, drawn_box);
  if (r.refined) take_agreeing_tie(judge, depth, r, *refinement, drawn, drawn_box);
  *near = near_silhouette(drawn, kNearPx, &drawn_box);
  r.timings.agreement_us = micros_since(lap);
  return r;
}

double PropTracker::agreement_of(const Pose& pose, std::optional<double> residual_m, const cv::Mat& judge,
                                 const cv::Mat& depth, cv::Mat& drawn, cv::Rect& drawn_box) const {
  const Vertices posed = placed(bundle_.model.deformed(pose.weights) * pose.R.transpose(), pose.t);
  cv::Mat drawn_depth;
  drawn = rendered_sections(posed, bundle_.model.faces, face_sections_, k_, judge.rows, judge.cols, &drawn_depth, &drawn_box);
  const cv::Mat hidden_px = hidden(judge, drawn, drawn_depth, depth, kOccluderMarginM, &drawn_box);
  const cv::Mat through_px = seen_through(judge, drawn, drawn_depth, depth, kOccluderMarginM, &drawn_box);
  return agreement(judge, drawn, residual_m, fit_cap_m_, &hidden_px, &through_px, &drawn_box);
}

void PropTracker::take_agreeing_tie(const cv::Mat& judge, const cv::Mat& depth, PropResult& r, Refinement& refinement,
                                    cv::Mat& drawn, cv::Rect& drawn_box) const {
  std::vector<Refinement> ties = std::move(refinement.ties);
  const double chosen = r.confidence;
  // Whether the depth's choice turned away from the last frame's pose: decided once, before a tie replaces it.
  const bool turned_away = previous_ && rotation_deg(r.pose.R, previous_->pose.R) > kSamePoseDeg;
  double best = -1;
  for (Refinement& tie : ties) {
    const double bar = chosen + tie_margin(turned_away, tie.pose.R);
    if (bar >= 1.0) continue;  // it cannot agree that much better (agreement is at most 1)
    cv::Mat tie_drawn;
    cv::Rect tie_box;
    const double a = agreement_of(tie.pose, tie.residual_m, judge, depth, tie_drawn, tie_box);
    if (!(a > bar) || !(a > best)) continue;
    best = a;
    r.confidence = a, r.pose = tie.pose, r.residual_m = tie.residual_m;
    refinement.pose = tie.pose, refinement.residual_m = tie.residual_m;
    drawn = std::move(tie_drawn), drawn_box = tie_box;
  }
}

double PropTracker::tie_margin(bool turned_away, const Eigen::Matrix3d& tie) const {
  return turned_away && rotation_deg(tie, previous_->pose.R) <= kSamePoseDeg ? keep_agreement_ : tie_agreement_;
}

int PropTracker::incumbent(const std::vector<Segmentation>& candidates) const {
  if (!region_box_) return -1;
  const auto [u0, v0, u1, v1] = *region_box_;
  const cv::Rect box(u0, v0, u1 - u0, v1 - v0);  // every pixel of last frame's region lies inside
  const cv::Mat last = region_mask_(box);
  int best = -1;
  double most = 0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    const int shared = cv::countNonZero(((*candidates[i].sections)(box) != kBackground) & last);
    const double overlap = static_cast<double>(shared) / (candidates[i].count + region_count_ - shared);
    if (overlap > most) best = static_cast<int>(i), most = overlap;
  }
  return best;
}

std::optional<Segmentation> PropTracker::region_followed(const ColourView& colour, const cv::Mat& depth) {
  std::vector<Segmentation> between;
  for (const Segmentation& c : segmenter_.candidates(colour, depth, false, &*region_box_))
    if (c.found) between.push_back(c);
  const int i = incumbent(between);
  if (i < 0) return std::nullopt;
  trimmed_.emplace_back();
  between[static_cast<size_t>(i)].sections->copyTo(trimmed_.back());
  return segmenter_.segmentation(trimmed_.back(), between[static_cast<size_t>(i)].bbox.data());
}

bool PropTracker::among(const Segmentation& region, const std::vector<Segmentation>& found) const {
  const cv::Mat mask = *region.sections != kBackground;
  return std::any_of(found.begin(), found.end(),
                     [&](const Segmentation& c) { return iou(mask, *c.sections != kBackground) > same_region_; });
}

const PropResult& PropTracker::track(const ColourView& colour, const cv::Mat& depth) {
  auto lap = Clock::now();
  const auto start = lap;
  const bool search_all = search_next_ || since_search_ + 1 >= search_every_;
  since_search_ = search_all ? 0 : since_search_ + 1;
  trimmed_.clear();
  std::vector<Segmentation> candidates, further;
  // Segmented first: the search's candidates reuse the segmenter's buffers.
  const std::optional<Segmentation> followed_region =
      search_all && region_box_ ? region_followed(colour, depth) : std::nullopt;
  const int wider = region_box_ ? 0 : wider_;  // no track held: the wider search's regions come too
  for (const Segmentation& c : segmenter_.candidates(colour, depth, search_all, region_box_ ? &*region_box_ : nullptr, wider))
    if (c.found) (c.wider ? further : candidates).push_back(c);
  if (followed_region && !among(*followed_region, candidates) && !among(*followed_region, further))
    candidates.push_back(*followed_region);
  const double segment_us = micros_since(lap);
  if (candidates.empty()) {
    segmenter_.follow(nullptr);
    previous_.reset(), previous_near_.release(), region_box_.reset();
    search_next_ = true;
    result_ = PropResult{};
    result_.timings.segment_us = segment_us;
    result_.timings.total_us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    return result_;
  }
  int followed = incumbent(candidates);
  if (followed > 0) {  // the region followed is fitted first
    std::rotate(candidates.begin(), candidates.begin() + followed, candidates.begin() + followed + 1);
    followed = 0;
  }
  std::vector<PropResult> fits;
  std::vector<Refinement> refinements(candidates.size() + further.size());  // sized once: fits point into them
  std::vector<cv::Mat> nears(candidates.size() + further.size());
  std::vector<double> agreements;
  StageTimings summed;
  // Fits regions in turn until one agrees `enough` (the prop: tracks on clutter agree far less); returns
  // how many were fitted.
  const double enough = region_box_ ? trusted_above_ : settled_above_;
  const auto fit_until = [&](const std::vector<Segmentation>& regions) {
    size_t n = 0;
    for (const Segmentation& region : regions) {
      const size_t i = fits.size();
      fits.push_back(fit_trimmed(colour, depth, region, &refinements[i], &nears[i]));
      agreements.push_back(fits.back().confidence);
      const StageTimings& t = fits.back().timings;
      summed.crop_us += t.crop_us, summed.network_us += t.network_us, summed.position_us += t.position_us;
      summed.refine_us += t.refine_us, summed.agreement_us += t.agreement_us;
      ++n;
      if (agreements.back() >= enough) break;
    }
    return n;
  };
  if (followed == 0 && !search_all) candidates.resize(1);  // between searches only the region followed is fitted
  candidates.resize(fit_until(candidates));
  int pick = choose(agreements, followed, switch_margin_);
  if (!further.empty() && agreements[static_cast<size_t>(pick)] < wider_below_) {
    // An acquisition nothing convinced: the regions next in rank too, one taken only on a convincing fit
    // (wider_below) that agrees clearly better.
    further.resize(fit_until(further));
    candidates.insert(candidates.end(), further.begin(), further.end());
    const int wider_pick = choose(agreements, pick, switch_margin_);
    if (agreements[static_cast<size_t>(wider_pick)] >= wider_below_) pick = wider_pick;
  }
  if (pick != followed && agreements[static_cast<size_t>(pick)] < acquire_above_)
    pick = followed;  // nothing else is convincing: the track stays where it is, or is lost
  const bool lost = pick < 0 || agreements[static_cast<size_t>(pick)] < lost_below_;
  if (pick < 0) pick = choose(agreements, -1, switch_margin_);  // lost: the best fit is still reported
  result_ = fits[static_cast<size_t>(pick)];
  result_.candidates = static_cast<int>(candidates.size());
  const Segmentation chosen = result_.segmentation;
  const Refinement& fitted = refinements[static_cast<size_t>(pick)];
  if (lost) {  // no pose explains its region well enough: lost, search again
    result_.tracked = false;
    segmenter_.follow(nullptr);
    previous_.reset(), previous_near_.release(), region_box_.reset();
    search_next_ = true;
  } else {
    segmenter_.follow(&chosen);
    region_box_ = chosen.bbox;
    cv::compare(*chosen.sections, kBackground, region_mask_, cv::CMP_NE);  // a copy (its buffer reused): the
                                                                          // trimmed regions are cleared next frame
    region_count_ = chosen.count;
    if (fitted.accepted) previous_ = fitted; else previous_.reset();
    previous_near_ = previous_ ? nears[static_cast<size_t>(pick)] : cv::Mat();
    search_next_ = result_.confidence < search_below_;
  }
  summed.segment_us = segment_us;
  summed.total_us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
  result_.timings = summed;
  return result_;
}

Tracker::Tracker(const TrackerOptions& options) : options_(options) {
  if (options.board) localiser_.emplace(*options.board, options.intrinsics, options.localisation);
  if (options.board && options.white_balance) white_balance_.emplace(*options.board, options.intrinsics);
  for (const std::string& folder : options.bundle_folders) {
    props_.push_back(std::make_unique<PropTracker>(load_bundle(folder), options));
    temporal_.emplace_back(options.temporal);
  }
  published_.resize(props_.size());
  workers_ = std::make_unique<Workers>(std::min(options.prop_threads, static_cast<int>(props_.size())));
}

void Tracker::process(const ColourView& colour, const cv::Mat& depth, double time_s,
                      const std::optional<Eigen::Isometry3d>& T_world_headset) {
  if (T_world_headset) {
    camera_ = camera_from_headset(*T_world_headset, options_.T_headset_camera);
    localisation_us_ = 0;
    headset_seen_ = true;
  } else if (!localiser_ && headset_seen_) {
    camera_.found = false;  // no pose for this frame: the last one is kept, reported lost
  } else if (localiser_) {
    Clock::time_point lap = Clock::now();
    camera_ = localiser_->locate(colour);
    localisation_us_ = micros_since(lap);
  }
  ColourView balanced = colour;
  if (white_balance_) {
    // Only a pose from the board this frame says where its paper is in this image.
    const bool board_now = camera_.found && camera_.source == CameraPoseSource::board;
    white_ = white_balance_->measure(colour, board_now ? camera_.T_world_camera : std::nullopt);
    balanced = white_balance_->apply(colour, balanced_);
  }
  workers_->run(props_.size(), [&](size_t i) { track_prop(i, balanced, depth, time_s); });
}

void Tracker::track_prop(size_t i, const ColourView& colour, const cv::Mat& depth, double time_s) {
  const std::optional<Eigen::Isometry3d>& world_camera = camera_.T_world_camera;
  const PropResult& r = props_[i]->track(colour, depth);
  std::optional<Measurement> m;
  if (r.tracked) {
    m = Measurement{r.pose.R, r.pose.t, r.pose.weights, r.confidence};
    if (world_camera) m->R = world_camera->linear() * m->R, m->t = *world_camera * m->t;
  }
  if (published_[i].world != world_camera.has_value()) {  // the frame changed (the board first seen): start afresh
    temporal_[i] = Temporal(options_.temporal);
    published_[i].world = world_camera.has_value();
  }
  published_[i].state = temporal_[i].update(m, time_s);
}

}  // namespace vrp
