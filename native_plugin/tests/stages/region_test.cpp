// The region choice and the agreement on small scenes whose answers are known (the same scenes as
// python/tests/test_track.py holds the reference to).
#include <gtest/gtest.h>

#include <algorithm>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "agreement/agreement.hpp"
#include "core/errors.hpp"
#include "golden.hpp"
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

TEST(Region, ARegionTooLargeForThePropGivesPropSizedPartsAndAFitTrimsThem) {
  cv::Mat sections(80, 360, CV_8U, cv::Scalar(kBackground));
  cv::Mat depth(80, 360, CV_32F, cv::Scalar(1.0f));  // a wall far behind
  sections(cv::Rect(20, 20, 30, 30)).setTo(0);        // the prop at 0.50 m: two sections, 1200 px
  sections(cv::Rect(50, 20, 10, 30)).setTo(1);
  sections(cv::Rect(60, 20, 250, 30)).setTo(1);       // a long block of its colour against it
  depth(cv::Rect(20, 20, 290, 30)).setTo(0.50f);
  const vrp::RegionChooser chooser(2, vrp::RegionOptions{}, 0.04, 600.0);
  const int bbox[4] = {20, 20, 310, 50};
  std::vector<cv::Mat> found;
  ASSERT_EQ(chooser.candidates(sections, depth, bbox, found), 3);
  const cv::Rect prop(20, 20, 40, 30);
  const int pixels[3] = {8700, 2604, 4278}, on_prop[3] = {1200, 1200, 0};  // as the reference counts them
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(cv::countNonZero(found[i] != kBackground), pixels[i]) << i;
    EXPECT_EQ(cv::countNonZero(found[i](prop) != kBackground), on_prop[i]) << i;
  }
  EXPECT_EQ(cv::countNonZero(found[1].colRange(107, 360) != kBackground), 0);
  EXPECT_EQ(cv::countNonZero(found[2].colRange(0, 108) != kBackground), 0);
  cv::Mat drawn(80, 360, CV_8U, cv::Scalar(kBackground));
  sections(prop).copyTo(drawn(prop));  // the prop's fitted silhouette
  cv::Mat kept;
  vrp::trim(found[1], vrp::near_silhouette(drawn), kept);
  EXPECT_EQ(cv::countNonZero(kept != kBackground), 1200 + 8 * 30);  // the prop and the block's first 8 columns
}

// python: test_a_compact_region_with_more_pixels_than_the_prop_could_show_at_its_depth_is_too_large.
TEST(Region, ACompactRegionWithMorePixelsThanThePropCouldShowAtItsDepthIsTooLarge) {
  const vrp::RegionChooser chooser(2, vrp::RegionOptions{}, 0.04, 600.0);
  for (const int side : {90, 110}) {  // RMS spread 37 and 45 px, both under 60; the disc at 0.5 m is 7238 px
    cv::Mat sections(160, 200, CV_8U, cv::Scalar(kBackground));
    cv::Mat depth(160, 200, CV_32F, cv::Scalar(1.0f));  // a wall far behind
    sections(cv::Rect(20, 20, side / 2, side)).setTo(0);
    sections(cv::Rect(20 + side / 2, 20, side - side / 2, side)).setTo(1);
    depth(cv::Rect(20, 20, side, side)).setTo(0.5f);
    const int bbox[4] = {20, 20, 20 + side, 20 + side};
    std::vector<cv::Mat> found;
    const int n = chooser.candidates(sections, depth, bbox, found);
    std::vector<int> pixels;
    for (int i = 0; i < n; ++i) pixels.push_back(cv::countNonZero(found[static_cast<size_t>(i)] != kBackground));
    if (side == 90) EXPECT_EQ(pixels, (std::vector<int>{8100})) << "8100 <= 1.25 x 7238: the prop's size";
    else EXPECT_EQ(pixels, (std::vector<int>{12100, 10142, 10142})) << "too large: the whole, then its parts";
  }
}

// python: test_a_block_face_of_the_props_colour_meeting_it_at_a_crease_is_left_out_of_its_part.
TEST(Region, ABlockFaceOfThePropsColourMeetingItAtACreaseIsLeftOutOfItsPart) {
  cv::Mat sections(120, 200, CV_8U, cv::Scalar(kBackground));
  cv::Mat depth(120, 200, CV_32F, cv::Scalar(1.0f));  // a wall far behind
  sections(cv::Rect(40, 30, 30, 60)).setTo(0);         // the prop at 0.50 m, facing the camera
  sections(cv::Rect(70, 30, 30, 60)).setTo(1);
  sections(cv::Rect(100, 30, 40, 60)).setTo(1);        // a block's face of its colour, 2 mm further each pixel
  depth(cv::Rect(40, 30, 60, 60)).setTo(0.5f);
  for (int u = 0; u < 40; ++u) depth(cv::Rect(100 + u, 30, 1, 60)).setTo(0.5f + 0.002f * static_cast<float>(u));
  const vrp::Pinhole camera{600.0, 100.0, 60.0};
  const cv::Mat marked = vrp::creases(depth, camera, vrp::RegionOptions{}, cv::Rect(0, 0, 200, 120));
  std::vector<int> at;
  for (int u = 90; u < 110; ++u)
    if (marked.at<uint8_t>(60, u)) at.push_back(u);
  EXPECT_EQ(at, (std::vector<int>{95, 96, 97, 98, 99, 100, 101}));
  EXPECT_EQ(cv::countNonZero(marked(cv::Rect(60, 60, 30, 1))) + cv::countNonZero(marked(cv::Rect(110, 60, 20, 1))), 0);
  const int bbox[4] = {40, 30, 140, 90};
  std::vector<cv::Mat> found;
  ASSERT_EQ(vrp::RegionChooser(2, vrp::RegionOptions{}, 0.04, 600.0).candidates(sections, depth, bbox, found), 1);
  const vrp::RegionChooser chooser(2, vrp::RegionOptions{}, 0.04, 600.0, std::array<double, 2>{100.0, 60.0});
  ASSERT_EQ(chooser.candidates(sections, depth, bbox, found), 4);
  const int pixels[4] = {6000, 3662, 2288, 2288};  // as the reference counts them
  for (int i = 0; i < 4; ++i) EXPECT_EQ(cv::countNonZero(found[static_cast<size_t>(i)] != kBackground), pixels[i]) << i;
  EXPECT_EQ(cv::countNonZero(found[1](cv::Rect(40, 30, 60, 60)) != kBackground), 3492);
  EXPECT_EQ(cv::countNonZero(found[1](cv::Rect(100, 30, 40, 60)) != kBackground), 170);  // on creases only
  EXPECT_EQ(cv::countNonZero(found[1].colRange(105, 200) != kBackground), 0);
}

// The same creases as the reference to the pixel, on rendered depth (the golden frames, in the room and among clutter).
TEST(Region, CreasesOfGoldenDepthFramesAreTheReferences) {
  namespace golden = vrp::golden;
  std::vector<golden::Prop> props = golden::props(), among_clutter = golden::props(VRP_TEST_CLUTTER_DIR);
  ASSERT_FALSE(props.empty());
  ASSERT_FALSE(among_clutter.empty());
  props.insert(props.end(), among_clutter.begin(), among_clutter.end());
  for (const auto& p : props) {
    const vrp::Intrinsics k = golden::intrinsics(p);
    for (const auto& frame : p.doc.at("frames")) {
      const cv::Mat depth = golden::depth_metres(p, frame);
      const cv::Mat marked = vrp::creases(depth, {k.fx, k.cx, k.cy}, vrp::RegionOptions{}, cv::Rect(0, 0, depth.cols, depth.rows));
      EXPECT_EQ(cv::countNonZero(marked), frame.at("crease_pixels").get<int>()) << p.name;
    }
  }
}

TEST(Region, ASearchKeepsTheTracksOwnRegionHoweverItRanks) {
  cv::Mat sections(60, 120, CV_8U, cv::Scalar(kBackground));
  sections(cv::Rect(5, 5, 20, 20)).setTo(0);    // one section, 400 px
  sections(cv::Rect(40, 5, 20, 10)).setTo(0);   // two sections, 400 px: ranked first
  sections(cv::Rect(40, 15, 20, 10)).setTo(1);
  sections(cv::Rect(5, 40, 30, 10)).setTo(1);   // one section, 300 px
  vrp::RegionOptions one;
  one.candidates = 1;
  const vrp::RegionChooser chooser(2, one, std::nullopt, std::nullopt);
  const int bbox[4] = {5, 5, 60, 50};
  std::vector<cv::Mat> found;
  ASSERT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found), 1);
  EXPECT_EQ(cv::countNonZero(found[0] != kBackground), 400);
  const std::array<int, 4> below{0, 38, 40, 52}, first{38, 0, 70, 30};  // as the reference's test
  ASSERT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found, -1, &below), 2);
  EXPECT_EQ(cv::countNonZero(found[1] != kBackground), 300);
  EXPECT_NE(found[1].at<uint8_t>(45, 10), kBackground);
  EXPECT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found, -1, &first), 1);  // already there
}

TEST(Region, AWiderSearchAddsTheRegionsNextInRankAndTakesNoneAway) {
  cv::Mat sections(60, 120, CV_8U, cv::Scalar(kBackground));
  sections(cv::Rect(5, 5, 20, 20)).setTo(0);    // as the reference's test
  sections(cv::Rect(40, 5, 20, 10)).setTo(0);
  sections(cv::Rect(40, 15, 20, 10)).setTo(1);
  sections(cv::Rect(5, 40, 30, 10)).setTo(1);
  vrp::RegionOptions one;
  one.candidates = 1;
  const vrp::RegionChooser chooser(2, one, std::nullopt, std::nullopt);
  const int bbox[4] = {5, 5, 60, 50};
  std::vector<cv::Mat> found;
  int first = -1;
  ASSERT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found, -1, nullptr, 1, &first), 2);
  EXPECT_EQ(first, 1);
  EXPECT_NE(found[0].at<uint8_t>(10, 50), kBackground);   // as without it
  EXPECT_NE(found[1].at<uint8_t>(10, 10), kBackground);   // the next in rank
  EXPECT_EQ(cv::countNonZero(found[1] != kBackground), 400);
  ASSERT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found, -1, nullptr, 5, &first), 3);  // as many as there are
  EXPECT_EQ(cv::countNonZero(found[2] != kBackground), 300);
  const std::array<int, 4> below{0, 38, 40, 52};   // the track's own region, kept by a search, is not a wider one again
  ASSERT_EQ(chooser.candidates(sections, cv::Mat(), bbox, found, -1, &below, 5, &first), 3);
  EXPECT_EQ(first, 2);
  EXPECT_EQ(cv::countNonZero(found[1] != kBackground), 300);
  EXPECT_NE(found[2].at<uint8_t>(10, 10), kBackground);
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
  cv::Mat at_edge(60, 100, CV_8U, cv::Scalar(kBackground));  // a pose at the frame's corner, the same colour beside it
  at_edge(cv::Rect(0, 40, 10, 20)).setTo(0);
  cv::Mat region_at_edge = at_edge.clone();
  region_at_edge(cv::Rect(10, 40, 4, 20)).setTo(0);
  EXPECT_DOUBLE_EQ(vrp::overlap_and_labels(region_at_edge, at_edge).first, 200.0 / 280.0);
  EXPECT_DOUBLE_EQ(vrp::fit_quality(std::nullopt, 0.01), vrp::kUnrefinedFitQuality);
  EXPECT_DOUBLE_EQ(vrp::fit_quality(0.0025, 0.01), 0.75);
  EXPECT_DOUBLE_EQ(vrp::fit_quality(0.05, 0.01), 0.0);
}

// The sections and depths drawn in the box around the mesh are those of drawing its faces far to
// near on the whole frame, also for a mesh running off the frame's edge.
TEST(Agreement, RenderedSectionsAreThoseOfDrawingTheFacesOnTheWholeFrame) {
  const vrp::PropModel model = vrp::load_bundle(vrp::golden::bundle_folder("cup")).model;
  vrp::Intrinsics k;
  k.fx = 622.084, k.fy = 622.154, k.cx = 426.034, k.cy = 245.07, k.width = 848, k.height = 480;  // a D435
  const std::vector<uint8_t> face_sections = vrp::face_sections_of(model);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (const double x : {0.0, -0.41, 0.407}) {  // in view; about half off the left edge; off the right
    const vrp::Vertices posed = (model.vertices * R.transpose()).rowwise() + Eigen::RowVector3d(x, 0.05, 0.6);
    cv::Mat depth;
    cv::Rect box;
    const cv::Mat drawn = vrp::rendered_sections(posed, model.faces, face_sections, k, k.height, k.width, &depth, &box);
    cv::Mat want(k.height, k.width, CV_8U, cv::Scalar(kBackground)), want_depth(k.height, k.width, CV_32F, cv::Scalar(0));
    std::vector<std::pair<double, int>> order;
    for (Eigen::Index f = 0; f < model.faces.rows(); ++f)
      order.emplace_back(-(posed(model.faces(f, 0), 2) + posed(model.faces(f, 1), 2) + posed(model.faces(f, 2), 2)) / 3, static_cast<int>(f));
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [minus_z, f] : order) {
      cv::Point corners[3];
      for (int c = 0; c < 3; ++c) {
        const Eigen::RowVector3d p = posed.row(model.faces(f, c));
        corners[c] = {static_cast<int>(std::nearbyint((k.fx * p.x() / p.z() + k.cx) * 4)),
                      static_cast<int>(std::nearbyint((k.fy * p.y() / p.z() + k.cy) * 4))};
      }
      const cv::Point* polygon = corners;
      const int three = 3;
      cv::fillPoly(want, &polygon, &three, 1, cv::Scalar(face_sections[static_cast<size_t>(f)]), cv::LINE_8, 2);
      cv::fillPoly(want_depth, &polygon, &three, 1, cv::Scalar(-minus_z), cv::LINE_8, 2);
    }
    EXPECT_GT(cv::countNonZero(want != kBackground), 1000) << x;
    EXPECT_EQ(cv::countNonZero(drawn != want), 0) << x;
    EXPECT_EQ(cv::countNonZero(depth != want_depth), 0) << x;
    // Looking in the drawing's box alone gives what looking over the whole frame gives.
    EXPECT_EQ(cv::countNonZero(drawn(box) != kBackground), cv::countNonZero(drawn != kBackground)) << x;
    cv::Mat region(drawn.size(), CV_8U, cv::Scalar(kBackground));   // the silhouette 5 px to the right
    drawn(cv::Rect(0, 0, drawn.cols - 5, drawn.rows)).copyTo(region(cv::Rect(5, 0, drawn.cols - 5, drawn.rows)));
    cv::Mat measured = depth.clone();
    measured.setTo(0.55f, region == kBackground);   // in front of the mesh where the region lacks the silhouette
    const cv::Mat everywhere = vrp::hidden(region, drawn, depth, measured), inside = vrp::hidden(region, drawn, depth, measured,
                                                                                                  vrp::kOccluderMarginM, &box);
    EXPECT_EQ(cv::countNonZero(everywhere != inside), 0) << x;
    EXPECT_EQ(vrp::overlap_and_labels(region, drawn, vrp::kNearPx, &everywhere),
              vrp::overlap_and_labels(region, drawn, vrp::kNearPx, &everywhere, nullptr, &box)) << x;
    EXPECT_EQ(cv::countNonZero(vrp::near_silhouette(drawn) != vrp::near_silhouette(drawn, vrp::kNearPx, &box)), 0) << x;
  }
}

// A pose 0.5 m away showing a 20 x 20 px square of section 0 (drawn, drawn_depth), whose region
// (sections) holds only the square's left half.
struct HalfSegmented {
  cv::Mat drawn, drawn_depth, sections;
};
HalfSegmented half_segmented_square() {
  HalfSegmented out{cv::Mat(60, 100, CV_8U, cv::Scalar(kBackground)), cv::Mat(60, 100, CV_32F, cv::Scalar(0)), {}};
  out.drawn(cv::Rect(10, 10, 20, 20)).setTo(0);
  out.drawn_depth.setTo(0.5, out.drawn != kBackground);
  out.sections = out.drawn.clone();
  out.sections(cv::Rect(20, 0, 80, 60)).setTo(kBackground);
  return out;
}

// python: test_silhouette_pixels_hidden_by_something_nearer_do_not_count_against_the_pose.
TEST(Agreement, SilhouettePixelsHiddenBySomethingNearerDoNotCountAgainstThePose) {
  const auto [drawn, drawn_depth, sections] = half_segmented_square();
  const std::pair<double, bool> cases[] = {{0.03, true}, {vrp::kOccluderMarginM / 2, false}, {-0.03, false}};
  for (const auto& [in_front, is_hidden] : cases) {
    cv::Mat depth(60, 100, CV_32F, cv::Scalar(0.5 - in_front));
    depth.setTo(0.5, sections != kBackground);
    const cv::Mat hidden_px = vrp::hidden(sections, drawn, drawn_depth, depth);
    EXPECT_EQ(cv::countNonZero(hidden_px), is_hidden ? 200 : 0) << in_front;
    EXPECT_DOUBLE_EQ(vrp::overlap_and_labels(sections, drawn, vrp::kNearPx, &hidden_px).first, is_hidden ? 1.0 : 0.5) << in_front;
  }
  EXPECT_EQ(cv::countNonZero(vrp::hidden(sections, drawn, drawn_depth, cv::Mat::zeros(60, 100, CV_32F))), 0);
  EXPECT_THROW(vrp::hidden(sections, drawn, drawn_depth, cv::Mat::zeros(60, 100, CV_16U)), vrp::Error);  // depth in mm
}

// python: test_silhouette_pixels_the_camera_sees_past_count_several_times_against_the_pose.
TEST(Agreement, SilhouettePixelsTheCameraSeesPastCountSeveralTimesAgainstThePose) {
  const auto [drawn, drawn_depth, sections] = half_segmented_square();
  const std::pair<double, int> cases[] = {{0.03, 200}, {vrp::kOccluderMarginM / 2, 0}, {-0.03, 0}};
  for (const auto& [behind, through] : cases) {
    cv::Mat depth(60, 100, CV_32F, cv::Scalar(0.5 + behind));
    depth.setTo(0.5, sections != kBackground);
    const cv::Mat through_px = vrp::seen_through(sections, drawn, drawn_depth, depth);
    EXPECT_EQ(cv::countNonZero(through_px), through) << behind;
    const cv::Rect box(10, 10, 20, 20);
    const cv::Mat inside = vrp::seen_through(sections, drawn, drawn_depth, depth, vrp::kOccluderMarginM, &box);
    EXPECT_EQ(cv::countNonZero(inside != through_px), 0) << behind;
    EXPECT_DOUBLE_EQ(vrp::overlap_and_labels(sections, drawn, vrp::kNearPx, nullptr, &through_px).first,
                     200.0 / (400 + (vrp::kSeenThroughWeight - 1) * through)) << behind;
  }
  static_assert(vrp::kSeenThroughWeight > 1, "seen-through pixels weigh more than a shadowed one");
  EXPECT_EQ(cv::countNonZero(vrp::seen_through(sections, drawn, drawn_depth, cv::Mat::zeros(60, 100, CV_32F))), 0);
  EXPECT_THROW(vrp::seen_through(sections, drawn, drawn_depth, cv::Mat::zeros(60, 100, CV_16U)), vrp::Error);
}

}  // namespace
