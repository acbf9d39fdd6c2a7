// The region choice and the agreement on small scenes whose answers are known (the same scenes as
// python/tests/test_track.py holds the reference to).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "agreement/agreement.hpp"
#include "region/region.hpp"

namespace {

using vrp::kBackground;

TEST(Region, ABlockInFrontOfThePropIsPartedFromItByDepth) {
  cv::Mat sections(80, 120, CV_8U, cv::Scalar(kBackground));
  cv::Mat depth(80, 120, CV_32F, cv::Scalar(1.0f));  // a wall far behind
  sections(cv::Rect(20, 20, 30, 30)).setTo(0);        // the prop at 0.50 m: two sections
  sections(cv::Rect(50, 20, 10, 30)).setTo(1);
  depth(cv::Rect(20, 20, 40, 30)).setTo(0.50f);
  sections(cv::Rect(60, 20, 30, 30)).setTo(1);        // a block of its colour 5 cm nearer, touching it
  depth(cv::Rect(60, 20, 30, 30)).setTo(0.45f);
  const vrp::RegionChooser chooser(2, vrp::RegionOptions{}, 0.2, 600.0);
  const int bbox[4] = {20, 20, 90, 50};
  std::vector<cv::Mat> found;
  ASSERT_EQ(chooser.candidates(sections, depth, bbox, found), 3);
  EXPECT_EQ(cv::countNonZero(found[0] != kBackground), 2100);  // the whole region
  EXPECT_EQ(cv::countNonZero(found[1] != kBackground), 1200);  // parted at the finer step: the prop...
  EXPECT_EQ(cv::countNonZero(found[2] != kBackground), 900);   // ...and the block
  EXPECT_NE(found[1].at<uint8_t>(30, 30), kBackground);
  EXPECT_EQ(found[1].at<uint8_t>(30, 75), kBackground);
  EXPECT_NE(found[2].at<uint8_t>(30, 75), kBackground);
}

TEST(Region, TheRegionFollowedChangesOnlyForAClearlyBetterAgreement) {
  EXPECT_EQ(vrp::choose({0.2, 0.9, 0.5}, -1, 0.1), 1);
  EXPECT_EQ(vrp::choose({0.85, 0.9}, 0, 0.1), 0);
  EXPECT_EQ(vrp::choose({0.3, 0.9}, 0, 0.1), 1);
  EXPECT_EQ(vrp::choose({}, -1, 0.1), -1);
}

TEST(Agreement, CountsWhatThePoseLeavesUnexplainedNearItAndMislabelledPixels) {
  cv::Mat drawn(60, 100, CV_8U, cv::Scalar(kBackground));
  drawn(cv::Rect(10, 10, 10, 20)).setTo(0);
  drawn(cv::Rect(20, 10, 10, 20)).setTo(1);
  EXPECT_EQ(vrp::overlap_and_labels(drawn.clone(), drawn), std::make_pair(1.0, 1.0));
  cv::Mat far = drawn.clone();
  far(cv::Rect(70, 40, 30, 20)).setTo(0);  // clutter the region merged with, far off
  EXPECT_EQ(vrp::overlap_and_labels(far, drawn), std::make_pair(1.0, 1.0));
  cv::Mat near = drawn.clone();
  near(cv::Rect(30, 10, 4, 20)).setTo(1);  // the same colour right beside the silhouette
  EXPECT_DOUBLE_EQ(vrp::overlap_and_labels(near, drawn).first, 400.0 / 480.0);
  cv::Mat swapped = drawn.clone();
  swapped(cv::Rect(10, 10, 10, 20)).setTo(1);  // the right colours in the wrong places
  EXPECT_EQ(vrp::overlap_and_labels(swapped, drawn), std::make_pair(1.0, 0.5));
  EXPECT_DOUBLE_EQ(vrp::fit_quality(std::nullopt, 0.01), vrp::kUnrefinedFitQuality);
  EXPECT_DOUBLE_EQ(vrp::fit_quality(0.0025, 0.01), 0.75);
  EXPECT_DOUBLE_EQ(vrp::fit_quality(0.05, 0.01), 0.0);
}

}  // namespace
