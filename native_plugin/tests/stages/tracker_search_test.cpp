// The tracker's search rules (tracker/tracker.cpp, as tracker.py's): a search fits the region the
// track follows first, then the other candidates in rank, and ends at the first fit agreeing
// trusted_above (an acquisition, with no track held: settled_above). The golden frames of the box,
// every frame a search (search_every 1): frame 0 acquires, frame 1 searches with the track held.
// A search also adds the region followed as the ROIs segment it when none of its candidates is it.
// A tie continuing the track is kept when the depth's choice turns away from it.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "golden.hpp"
#include "tracker/tracker.hpp"

namespace vrp {
namespace {

struct Tracked {
  int candidates = 0;
  double confidence = 0;
  Pose pose;
};

// Tracks the golden frames of `p` with `options` and expects, frame by frame, the reference's
// regions fitted, agreement and pose taken.
void expect_the_references_tracking(const golden::Prop& p, const TrackerOptions& options) {
  const PropBundle bundle = load_bundle(golden::bundle_folder(p.name));
  PropTracker tracker(bundle, options);
  for (size_t i = 0; i < p.doc.at("frames").size(); ++i) {
    const auto& f = p.doc.at("frames").at(i);
    const cv::Mat bgr = golden::image(p, f, "color");
    const PropResult& r = tracker.track(golden::bgr_view(bgr), golden::depth_metres(p, f));
    ASSERT_TRUE(r.tracked) << "frame " << i;
    EXPECT_EQ(r.candidates, f.at("candidates").get<int>()) << "frame " << i;
    EXPECT_NEAR(r.confidence, f.at("agreement").get<double>(), 0.02) << "frame " << i;
    const Pose want = golden::pose(f.at("refine").at("taken"));
    EXPECT_LT(golden::rms_vertex_m(bundle.model, r.pose, want), 0.002) << "frame " << i;
    EXPECT_LT(golden::rotation_deg(r.pose.R, want.R), 1.0) << "frame " << i;
  }
}

// Each golden frame of the box (a search on every frame) tracked with these thresholds.
std::vector<Tracked> track_searching(double trusted_above, double settled_above) {
  std::vector<golden::Prop> props = golden::props();
  const auto box = std::find_if(props.begin(), props.end(), [](const golden::Prop& p) { return p.name == "box"; });
  EXPECT_NE(box, props.end());
  const golden::Prop& p = *box;
  TrackerOptions options;
  options.intrinsics = golden::intrinsics(p);
  options.search_every = 1;
  options.trusted_above = trusted_above;
  options.settled_above = settled_above;
  PropTracker tracker(load_bundle(golden::bundle_folder(p.name)), options);
  std::vector<Tracked> out;
  for (const auto& f : p.doc.at("frames")) {
    const cv::Mat bgr = golden::image(p, f, "color");
    const PropResult& r = tracker.track(golden::bgr_view(bgr), golden::depth_metres(p, f));
    EXPECT_TRUE(r.tracked);
    out.push_back({r.candidates, r.confidence, r.pose});
  }
  return out;
}

TEST(TrackerSearch, ASearchEndsAtTheFirstFitItTrustsAndOtherwiseFitsEveryCandidate) {
  const TrackerOptions defaults;
  // The box's fits agree ~0.88: trusted at the defaults.
  const std::vector<Tracked> trusted = track_searching(defaults.trusted_above, defaults.settled_above);
  const std::vector<Tracked> doubted = track_searching(2.0, 2.0);   // nothing trusted (agreement is at most 1)
  ASSERT_EQ(trusted.size(), 2u);
  ASSERT_EQ(doubted.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(trusted[i].candidates, 1) << "frame " << i;   // the first fit (the region followed on frame 1) trusted
    EXPECT_GT(doubted[i].candidates, 1) << "frame " << i;   // every candidate fitted, the box's fit still chosen
    EXPECT_GT(trusted[i].confidence, 0.6) << "frame " << i;
    EXPECT_NEAR(trusted[i].confidence, doubted[i].confidence, 1e-9) << "frame " << i;
    EXPECT_LT((trusted[i].pose.t - doubted[i].pose.t).norm(), 1e-9) << "frame " << i;
  }
  // An acquisition's bar is its own: above the box's 0.88 it fits on, the search with the track held does not.
  const std::vector<Tracked> unsettled = track_searching(defaults.trusted_above, 0.9);
  ASSERT_EQ(unsettled.size(), 2u);
  EXPECT_GT(unsettled[0].candidates, 1);
  EXPECT_EQ(unsettled[1].candidates, 1);
}

// The box among clutter, a search on every frame: on frame 1 none of the whole frame's candidates is
// the region the track follows, which the search adds as the ROIs segment it (tracker.py's
// Tracker._region_followed); the native tracker fits as many regions and ends where the reference did.
TEST(TrackerSearch, ASearchAddsTheRegionFollowedWhenNoneOfItsCandidatesIsIt) {
  const std::vector<golden::Prop> props = golden::props(VRP_TEST_FOLLOWED_DIR);
  ASSERT_EQ(props.size(), 1u);
  const golden::Prop& p = props[0];
  ASSERT_TRUE(p.doc.at("frames").at(1).at("region_followed_added").get<bool>()) << "the golden frames do not show the case";
  TrackerOptions options;
  options.intrinsics = golden::intrinsics(p);
  options.search_every = 1;
  expect_the_references_tracking(p, options);
}

// The cup among clutter, its handle hidden (tracker.py's Tracker._tie_margin): frame 0 takes a
// turn of the flip search fitted in full as a tie; on frame 1 the depth's choice turns away from the
// track and the tie continuing it is kept. The native tracker takes the poses the reference took.
TEST(TrackerSearch, ATieContinuingTheTrackIsKeptWhenTheDepthsChoiceTurnsAway) {
  const std::vector<golden::Prop> props = golden::props(VRP_TEST_KEPT_DIR);
  ASSERT_EQ(props.size(), 1u);
  const golden::Prop& p = props[0];
  const auto& second = p.doc.at("frames").at(1).at("refine");
  ASSERT_GT(golden::rotation_deg(golden::pose(second.at("result")).R, golden::pose(second.at("previous")).R), 45.0)
      << "the golden frames do not show the case";
  TrackerOptions options;
  options.intrinsics = golden::intrinsics(p);
  expect_the_references_tracking(p, options);
}

}  // namespace
}  // namespace vrp
