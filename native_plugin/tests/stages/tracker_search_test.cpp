// The tracker's search rules (tracker/tracker.cpp, as tracker.py's): a search with a track held fits
// the region followed first, and the other candidates only when that one agrees less than
// trusted_above. The golden frames of the box among clutter, every frame a search (search_every 1).
#include <gtest/gtest.h>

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

// Each golden frame of the box among clutter (a search on every frame) tracked with trusted_above.
std::vector<Tracked> track_searching(double trusted_above) {
  const golden::Prop p = golden::props(VRP_TEST_WIDER_DIR).at(0);
  TrackerOptions options;
  options.intrinsics = golden::intrinsics(p);
  options.search_every = 1;
  options.trusted_above = trusted_above;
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

TEST(TrackerSearch, ATrustedTrackIsTheOnlyRegionASearchFitsAndAnUntrustedOneHasTheOthersFittedToo) {
  const std::vector<Tracked> trusted = track_searching(0.0);   // every track trusted
  const std::vector<Tracked> doubted = track_searching(2.0);   // none (agreement is at most 1)
  ASSERT_EQ(trusted.size(), 2u);
  ASSERT_EQ(doubted.size(), 2u);
  // Frame 0 acquires (no track held yet): every candidate either way.
  EXPECT_EQ(trusted[0].candidates, doubted[0].candidates);
  EXPECT_GT(trusted[0].candidates, 1);
  // Frame 1 searches with the track held: trusted, its own region alone; doubted, the others too,
  // none agreeing clearly better, so the same region and pose.
  EXPECT_EQ(trusted[1].candidates, 1);
  EXPECT_GT(doubted[1].candidates, 1);
  EXPECT_DOUBLE_EQ(trusted[1].confidence, doubted[1].confidence);
  EXPECT_TRUE(trusted[1].pose.t.isApprox(doubted[1].pose.t, 1e-12));
}

}  // namespace
}  // namespace vrp
