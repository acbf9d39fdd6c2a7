// Segmentation, region choice and crop held to the Python reference (python/vrprop/track/segment.py,
// region.py, crop.py) on the golden frames: LUT classes, sections after the region rule (with
// depth), centroid, spread, crop box, network input and ROIs; and the depth-free path on the
// segmentation golden data (native_plugin/tests/data/segmentation).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "crop/crop.hpp"
#include "golden.hpp"
#include "segment/segment.hpp"

namespace vrp {
namespace {

constexpr double kSectionAgreement = 0.999;  // share of pixels whose section must equal the reference's

double agreement(const cv::Mat& a, const cv::Mat& b) {
  return 1.0 - static_cast<double>(cv::countNonZero(a != b)) / static_cast<double>(a.total());
}

void expect_roi(const golden::json& expected, const std::optional<Roi>& roi, const std::string& where) {
  if (expected.is_null()) {
    EXPECT_FALSE(roi.has_value()) << where;
    return;
  }
  ASSERT_TRUE(roi.has_value()) << where;
  EXPECT_EQ(expected.get<std::vector<int>>(), (std::vector<int>{roi->u0, roi->v0, roi->u1, roi->v1})) << where;
}

TEST(SegmentParity, LutClassesMatchTheReferenceOnEveryPixel) {
  const auto props = golden::props();
  ASSERT_FALSE(props.empty()) << "no golden data under " << VRP_TEST_TRACKING_DIR;
  for (const auto& p : props) {
    const PropBundle bundle = load_bundle(golden::bundle_folder(p.name));
    const ColourLut lut(bundle.sections, bundle.threshold);
    for (const auto& f : p.doc.at("frames")) {
      const cv::Mat bgr = golden::image(p, f, "color"), classes = golden::image(p, f, "classes");
      cv::Mat ours(bgr.size(), CV_8U);
      for (int v = 0; v < bgr.rows; ++v)
        for (int u = 0; u < bgr.cols; ++u) {
          const cv::Vec3b px = bgr.at<cv::Vec3b>(v, u);
          ours.at<uint8_t>(v, u) = lut(px[2], px[1], px[0]);
        }
      EXPECT_GE(agreement(ours, classes), kSectionAgreement) << p.name;
    }
  }
}

TEST(Segment, TheLutGivesEveryColourTheClassOfTheWholeCubesRuleForEveryShippedProp) {
  for (const char* name : {"box", "cup", "pizza", "sponge"}) {
    const PropBundle bundle = load_bundle(std::filesystem::path(VRP_TEST_PROPS_DIR) / name);
    const ColourLut lut(bundle.sections, bundle.threshold);
    // Every Gaussian at every colour: what the LUT's boxes around the ellipsoids must not change.
    const std::vector<uint8_t> expected = colour_classes(bundle.sections, bundle.threshold, true);
    size_t differ = 0, labelled = 0;
    for (size_t i = 0; i < expected.size(); ++i) {
      differ += lut(static_cast<uint8_t>(i >> 16), static_cast<uint8_t>(i >> 8), static_cast<uint8_t>(i)) != expected[i];
      labelled += expected[i] != kBackground;
    }
    EXPECT_EQ(differ, 0u) << name;
    EXPECT_GT(labelled, 1000u) << name << ": the rule labels almost no colour, so the comparison says little";
  }
}

TEST(SegmentParity, SectionsCentroidCropAndInputMatchTheReferenceWithDepth) {
  for (const auto& p : golden::props()) {
    const PropBundle bundle = load_bundle(golden::bundle_folder(p.name));
    const Intrinsics k = golden::intrinsics(p);
    Segmenter segmenter(bundle, SegmentOptions{}, k.fx);
    CropMaker crops(bundle);
    int frame = 0;
    for (const auto& f : p.doc.at("frames")) {
      const std::string where = p.name + " frame " + std::to_string(frame++);
      const cv::Mat bgr = golden::image(p, f, "color");
      const Segmentation s = segmenter.segment(golden::bgr_view(bgr), golden::depth_metres(p, f));
      EXPECT_GE(agreement(*s.sections, golden::image(p, f, "sections")), kSectionAgreement) << where;
      ASSERT_TRUE(s.found) << where;
      EXPECT_EQ(s.count, f.at("segmented_pixels").get<int>()) << where;
      EXPECT_NEAR(s.centroid[0], f.at("centroid")[0].get<double>(), 1e-9) << where;
      EXPECT_NEAR(s.centroid[1], f.at("centroid")[1].get<double>(), 1e-9) << where;
      EXPECT_NEAR(s.spread, f.at("spread").get<double>(), 1e-9) << where;
      const CropBox box = crop_box(s.centroid, bundle.crop.side_for(s.spread));
      EXPECT_EQ(f.at("crop_box").get<std::vector<int>>(), (std::vector<int>{box.u0, box.v0, box.side})) << where;
      cv::Mat input;
      cv::cvtColor(crops.network_input(golden::bgr_view(bgr), box, segmenter.lut()), input, cv::COLOR_RGB2BGR);
      const cv::Mat expected = golden::image(p, f, "input");
      cv::Mat diff;
      cv::absdiff(input, expected, diff);
      double worst = 0;
      cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
      EXPECT_LE(worst, 1.0) << where << ": the network input differs by more than 1/255";
      for (size_t r = 0; r < segmenter.rois().size(); ++r)
        expect_roi(f.at("rois_after").at(r), segmenter.rois()[r], where + " roi " + std::to_string(r));
    }
  }
}

TEST(SegmentParity, WithoutDepthTheSegmentationGoldenDataIsReproduced) {
  const std::filesystem::path root = std::filesystem::path(VRP_TEST_TRACKING_DIR).parent_path() / "segmentation";
  int frames = 0;
  for (const auto& entry : std::filesystem::directory_iterator(root)) {
    std::ifstream in(entry.path() / "golden.json");
    const golden::json doc = golden::json::parse(in);
    const PropBundle bundle = load_bundle(golden::bundle_folder(doc.at("prop").get<std::string>()));
    Segmenter segmenter(bundle, SegmentOptions{}, std::nullopt);
    for (const auto& f : doc.at("frames")) {
      const cv::Mat bgr = cv::imread((entry.path() / f.at("input").get<std::string>()).string(), cv::IMREAD_COLOR);
      const Segmentation s = segmenter.segment(golden::bgr_view(bgr), cv::Mat());
      const cv::Mat expected = cv::imread((entry.path() / f.at("sections").get<std::string>()).string(), cv::IMREAD_UNCHANGED);
      EXPECT_GE(agreement(*s.sections, expected), kSectionAgreement) << entry.path();
      EXPECT_EQ(s.count, f.at("segmented_pixels").get<int>()) << entry.path();
      ++frames;
    }
  }
  EXPECT_GT(frames, 0) << "no segmentation golden data under " << root;
}

TEST(Segment, AFrameWithoutThePropFindsNothingAndLosesTheRois) {
  const PropBundle bundle = load_bundle(golden::bundle_folder("box"));
  Segmenter segmenter(bundle, SegmentOptions{}, 600.0);
  const cv::Mat grey(480, 848, CV_8UC3, cv::Scalar(128, 128, 128));
  const Segmentation s = segmenter.segment(golden::bgr_view(grey), cv::Mat::zeros(480, 848, CV_32F));
  EXPECT_FALSE(s.found);
  EXPECT_EQ(s.count, 0);
  for (const auto& roi : segmenter.rois()) EXPECT_FALSE(roi.has_value());
}

TEST(Segment, ASectionNotSeenLastFrameIsSoughtAroundThePropNotAcrossTheFrame) {
  // The same scene as python/tests/test_track.py: two of the box's six faces seen, 40 x 40 px.
  const PropBundle bundle = load_bundle(golden::bundle_folder("box"));
  Segmenter segmenter(bundle, SegmentOptions{}, 600.0);
  cv::Mat sections(480, 848, CV_8U, cv::Scalar(kBackground));
  sections(cv::Rect(400, 200, 20, 40)).setTo(0);
  sections(cv::Rect(420, 200, 20, 40)).setTo(1);
  const int whole[4] = {0, 0, 848, 480};
  const Segmentation seen = segmenter.segmentation(sections, whole);
  segmenter.follow(&seen);
  const auto& rois = segmenter.rois();
  ASSERT_EQ(rois.size(), 6u);
  ASSERT_TRUE(rois[0] && rois[1]);
  EXPECT_EQ((std::vector<int>{rois[0]->u0, rois[0]->v0, rois[0]->u1, rois[0]->v1}), (std::vector<int>{382, 172, 438, 268}));
  for (size_t s = 2; s < rois.size(); ++s) {  // the prop's box, 40 x 40, grown by half its size and 8 px
    ASSERT_TRUE(rois[s].has_value()) << s;
    EXPECT_EQ((std::vector<int>{rois[s]->u0, rois[s]->v0, rois[s]->u1, rois[s]->v1}), (std::vector<int>{372, 172, 468, 268})) << s;
  }
  segmenter.follow(nullptr);  // the prop lost: every section searches the whole frame
  for (const auto& roi : segmenter.rois()) EXPECT_FALSE(roi.has_value());
}

}  // namespace
}  // namespace vrp
