// The localisation stage on boards drawn by OpenCV and seen from known camera poses (a homography
// of the printed board), and its C ABI. Python's reference is held to the same sequences in
// tests/test_native_tracker.py.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include <opencv2/imgproc.hpp>

#include "core/errors.hpp"
#include "localisation/localisation.hpp"
#include "golden.hpp"
#include "vrprop.h"

namespace {

constexpr double kPxPerM = 2000;      // the printed board's resolution: a 4 cm marker is 80 px
constexpr double kMarginM = 0.02;
const vrp::Intrinsics kD435{622.084, 622.154, 426.034, 245.07, 848, 480};

// T_camera_world of a camera 0.6 m from the board centre, tilted 25 deg about x and 10 deg about y.
Eigen::Isometry3d camera_from_world() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.436, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(0.175, Eigen::Vector3d::UnitY())).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.02, -0.01, 0.6);
  return T;
}

// The board printed by OpenCV, seen by `k` from T_camera_world, on a grey background, as RGB.
cv::Mat board_view(const vrp::BoardSpec& b, const Eigen::Isometry3d& T_cw, const vrp::Intrinsics& k = kD435) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary = cv::aruco::getPredefinedDictionary(vrp::dictionary_id(b.dictionary));
  const cv::Ptr<cv::aruco::GridBoard> board = cv::aruco::GridBoard::create(
      b.markers_x, b.markers_y, static_cast<float>(b.marker_length_m), static_cast<float>(b.marker_separation_m), dictionary,
      b.first_marker_id);
  const double w = b.markers_x * b.marker_length_m + (b.markers_x - 1) * b.marker_separation_m;
  const double h = b.markers_y * b.marker_length_m + (b.markers_y - 1) * b.marker_separation_m;
  const int margin = static_cast<int>(kMarginM * kPxPerM);
  cv::Mat printed;
  board->draw(cv::Size(static_cast<int>(std::lround(w * kPxPerM)) + 2 * margin, static_cast<int>(std::lround(h * kPxPerM)) + 2 * margin),
              printed, margin, 1);
  // Printed pixel (i, j) -> world metres (its centre) -> camera -> image.
  Eigen::Matrix3d to_world;
  to_world << 1 / kPxPerM, 0, 0.5 / kPxPerM - kMarginM - w / 2, 0, 1 / kPxPerM, 0.5 / kPxPerM - kMarginM - h / 2, 0, 0, 1;
  Eigen::Matrix3d plane;
  plane << T_cw.linear().col(0), T_cw.linear().col(1), T_cw.translation();
  Eigen::Matrix3d K;
  K << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  const Eigen::Matrix3d H = K * plane * to_world;
  cv::Matx33d Hcv;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Hcv(r, c) = H(r, c);
  cv::Mat grey;
  cv::warpPerspective(printed, grey, Hcv, cv::Size(k.width, k.height), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(90));
  cv::Mat rgb;
  cv::cvtColor(grey, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

vrp::ColourView view(const cv::Mat& image, bool bgra = false) {
  vrp::ColourView c;
  c.data = image.data, c.width = image.cols, c.height = image.rows, c.stride = image.step;
  c.channels = image.channels();
  if (bgra) c.red = 2, c.green = 1, c.blue = 0;
  return c;
}

double position_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) { return (a.translation() - b.translation()).norm(); }
double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / M_PI;
}

TEST(Localisation, TheBoardGivesTheCameraPoseItWasSeenFrom) {
  const vrp::BoardSpec board;
  vrp::Localiser localiser(board, kD435);
  const Eigen::Isometry3d truth = camera_from_world().inverse();
  const vrp::CameraPoseEstimate e = localiser.locate(view(board_view(board, camera_from_world())));
  ASSERT_TRUE(e.found);
  EXPECT_EQ(e.markers, 35);
  EXPECT_LT(e.reprojection_px, 0.5);
  EXPECT_LT(position_error_m(*e.T_world_camera, truth), 0.002);
  EXPECT_LT(rotation_error_deg(*e.T_world_camera, truth), 0.2);
}

TEST(Localisation, HalfTheBoardCoveredStillGivesThePose) {
  const vrp::BoardSpec board;
  vrp::Localiser localiser(board, kD435);
  cv::Mat image = board_view(board, camera_from_world());
  image(cv::Rect(0, 0, image.cols, image.rows / 2)).setTo(cv::Scalar(200, 150, 120));  // a sleeve over the far half
  const vrp::CameraPoseEstimate e = localiser.locate(view(image));
  ASSERT_TRUE(e.found);
  EXPECT_GE(e.markers, 8);
  EXPECT_LT(e.markers, 35);
  EXPECT_LT(position_error_m(*e.T_world_camera, camera_from_world().inverse()), 0.003);
}

TEST(Localisation, ChannelOrderDoesNotChangeThePose) {
  const vrp::BoardSpec board;
  const cv::Mat rgb = board_view(board, camera_from_world());
  cv::Mat bgra;
  cv::cvtColor(rgb, bgra, cv::COLOR_RGB2BGRA);
  vrp::Localiser a(board, kD435), b(board, kD435);
  const auto ea = a.locate(view(rgb)), eb = b.locate(view(bgra, true));
  ASSERT_TRUE(ea.found && eb.found);
  EXPECT_LT(position_error_m(*ea.T_world_camera, *eb.T_world_camera), 1e-9);
}

TEST(Localisation, WithoutTheBoardTheLastPoseIsKeptAndTheCameraIsLost) {
  const vrp::BoardSpec board;
  vrp::Localiser localiser(board, kD435);
  const cv::Mat blank(480, 848, CV_8UC3, cv::Scalar(90, 90, 90));
  const auto before = localiser.locate(view(blank));
  EXPECT_FALSE(before.found);
  EXPECT_FALSE(before.T_world_camera.has_value());
  EXPECT_EQ(before.markers, 0);
  const auto seen = localiser.locate(view(board_view(board, camera_from_world())));
  ASSERT_TRUE(seen.found);
  const auto after = localiser.locate(view(blank));
  EXPECT_FALSE(after.found);
  ASSERT_TRUE(after.T_world_camera.has_value());
  EXPECT_LT(position_error_m(*after.T_world_camera, *seen.T_world_camera), 1e-12);
  EXPECT_TRUE(std::isnan(after.reprojection_px));
}

TEST(Localisation, ABoardOfAnotherDictionaryOrOtherIdsIsNotTheBoard) {
  vrp::BoardSpec other;
  other.dictionary = "DICT_6X6_250";
  const cv::Mat image = board_view(other, camera_from_world());
  vrp::Localiser localiser(vrp::BoardSpec{}, kD435);
  EXPECT_FALSE(localiser.locate(view(image)).found);
  vrp::BoardSpec shifted;
  shifted.first_marker_id = 35;  // same dictionary, ids 35-69: none of ours
  shifted.dictionary = "DICT_4X4_100";
  vrp::BoardSpec ours;
  ours.dictionary = "DICT_4X4_100";
  vrp::Localiser ours_localiser(ours, kD435);
  const auto e = ours_localiser.locate(view(board_view(shifted, camera_from_world())));
  EXPECT_FALSE(e.found);
  EXPECT_EQ(e.markers, 0);
}

TEST(Localisation, AWrongScaleOfBoardIsRejectedByItsReprojection) {
  // The camera is told the markers are 4 cm apart at 1 cm gaps, but the printed gaps are 2 cm:
  // no single pose fits every corner.
  vrp::BoardSpec printed;
  printed.marker_separation_m = 0.02;
  printed.markers_y = 6;
  vrp::BoardSpec told;
  told.markers_y = 6;
  vrp::Localiser localiser(told, kD435, vrp::LocalisationOptions{2, 2.0});
  const auto e = localiser.locate(view(board_view(printed, camera_from_world())));
  EXPECT_FALSE(e.found);
  EXPECT_GT(e.markers, 20);
  EXPECT_GT(e.reprojection_px, 2.0);
}

TEST(Localisation, UnknownDictionariesAndImpossibleBoardsAreNamed) {
  vrp::BoardSpec b;
  b.dictionary = "DICT_9X9_50";
  try {
    vrp::Localiser l(b, kD435);
    FAIL() << "accepted an unknown dictionary";
  } catch (const vrp::Error& e) {
    EXPECT_NE(std::strstr(e.what(), "DICT_9X9_50"), nullptr) << e.what();
  }
  vrp::BoardSpec big;
  big.markers_x = 10, big.markers_y = 10;  // 100 ids in a dictionary of 50
  EXPECT_THROW(vrp::Localiser(big, kD435), vrp::Error);
}

TEST(Localisation, CornersFollowTheBoardFrameMovedToItsCentre) {
  const vrp::BoardSpec b;  // 5 x 7 markers of 4 cm at 1 cm: 0.24 x 0.34 m
  const auto first = vrp::marker_corners_world(b, 0);
  ASSERT_TRUE(first.has_value());
  EXPECT_NEAR((*first)[0].x(), -0.12, 1e-12);
  EXPECT_NEAR((*first)[0].y(), -0.17, 1e-12);
  EXPECT_NEAR((*first)[2].x(), -0.08, 1e-12);
  const auto last = vrp::marker_corners_world(b, 34);
  EXPECT_NEAR((*last)[2].x(), 0.12, 1e-12);
  EXPECT_NEAR((*last)[2].y(), 0.17, 1e-12);
  EXPECT_FALSE(vrp::marker_corners_world(b, 35).has_value());
  EXPECT_FALSE(vrp::marker_corners_world(b, -1).has_value());
}

// The C ABI: a tracker with a board reports the camera pose and world-frame props.
class LocalisationAbi : public ::testing::Test {
 protected:
  void TearDown() override { vrp_tracker_destroy(tracker_); }
  int32_t create(const vrp_board_options* board, const vrp_pose* headset_to_camera = nullptr) {
    vrp_tracker_options o;
    vrp_tracker_options_default(&o);
    o.bundle_paths = &path_, o.bundle_count = 1;
    o.board = board;
    if (headset_to_camera != nullptr) o.headset_to_camera = *headset_to_camera;
    return vrp_tracker_create(&o, &tracker_);
  }
  int32_t process(const cv::Mat& rgb, const vrp_pose* headset = nullptr, uint32_t size = sizeof(vrp_rgbd_frame)) {
    cv::Mat depth(rgb.rows, rgb.cols, CV_16U, cv::Scalar(600));
    vrp_rgbd_frame f{};
    f.size = sizeof f;
    f.width = static_cast<uint32_t>(rgb.cols), f.height = static_cast<uint32_t>(rgb.rows);
    f.color = rgb.data, f.color_format = VRP_PIXEL_RGB8;
    f.depth = depth.data, f.depth_format = VRP_DEPTH_U16, f.depth_scale = 0.001f;
    f.capture_time_ns = 42;
    f.headset_pose = headset;
    f.size = size;
    return vrp_tracker_process_frame(tracker_, &f);
  }
  std::string box_ = vrp::golden::bundle_folder("box");
  const char* path_ = box_.c_str();
  vrp_tracker* tracker_ = nullptr;
};

TEST_F(LocalisationAbi, TheCameraPoseComesFromTheBoard) {
  vrp_board_options b;
  vrp_board_options_default(&b);
  ASSERT_EQ(create(&b), VRP_OK) << vrp_last_error();
  ASSERT_EQ(process(board_view(vrp::BoardSpec{}, camera_from_world())), VRP_OK) << vrp_last_error();
  vrp_camera_pose pose{};
  pose.size = sizeof pose;
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK) << vrp_last_error();
  EXPECT_EQ(pose.tracking_state, VRP_TRACKING_TRACKING);
  EXPECT_EQ(pose.capture_time_ns, 42u);
  const Eigen::Vector3d truth = camera_from_world().inverse().translation();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(pose.position[i], truth[i], 0.002);
  EXPECT_GT(pose.confidence, 0.7f);
  vrp_localisation_info info{};
  info.size = sizeof info;
  ASSERT_EQ(vrp_tracker_get_localisation(tracker_, &info), VRP_OK);
  EXPECT_EQ(info.found, 1);
  EXPECT_EQ(info.markers, 35u);
  EXPECT_GT(info.localisation_us, 0.0f);

  ASSERT_EQ(process(cv::Mat(480, 848, CV_8UC3, cv::Scalar(90, 90, 90))), VRP_OK);
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK);
  EXPECT_EQ(pose.tracking_state, VRP_TRACKING_LOST);
  EXPECT_EQ(pose.confidence, 0.0f);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(pose.position[i], truth[i], 0.002);  // the last pose kept
  float weights[1];
  vrp_prop_state s{};
  s.size = sizeof s, s.weights = weights, s.weight_capacity = 1;
  ASSERT_EQ(vrp_tracker_get_result(tracker_, 0, &s), VRP_OK);
  EXPECT_EQ(s.frame, VRP_FRAME_WORLD);
}

TEST_F(LocalisationAbi, ATrackerWithoutABoardSaysSo) {
  ASSERT_EQ(create(nullptr), VRP_OK) << vrp_last_error();
  vrp_camera_pose pose{};
  pose.size = sizeof pose;
  EXPECT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "no board"), nullptr) << vrp_last_error();
  float weights[1];
  vrp_prop_state s{};
  s.size = sizeof s, s.weights = weights, s.weight_capacity = 1;
  ASSERT_EQ(process(cv::Mat(480, 848, CV_8UC3, cv::Scalar(90, 90, 90))), VRP_OK);
  ASSERT_EQ(vrp_tracker_get_result(tracker_, 0, &s), VRP_OK);
  EXPECT_EQ(s.frame, VRP_FRAME_CAMERA);
}

vrp_pose pose_of(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return vrp_pose{{static_cast<float>(T.translation().x()), static_cast<float>(T.translation().y()), static_cast<float>(T.translation().z())},
                  {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()), static_cast<float>(q.w())}};
}

Eigen::Isometry3d isometry(double angle_rad, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

Eigen::Isometry3d isometry_of(const vrp_camera_pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.orientation[3], p.orientation[0], p.orientation[1], p.orientation[2]).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]);
  return T;
}

TEST_F(LocalisationAbi, AHeadsetPoseWithTheExtrinsicGivesTheCameraPoseInsteadOfTheBoard) {
  const Eigen::Isometry3d X = isometry(1.4, {0.1, 1, 0.2}, {0.03, -0.02, 0.08});   // T_headset_camera
  const Eigen::Isometry3d H = isometry(0.6, {1, -0.3, 0.5}, {0.4, 1.6, -0.2});     // T_world_headset
  const vrp_pose x = pose_of(X), h = pose_of(H);
  vrp_board_options b;
  vrp_board_options_default(&b);
  ASSERT_EQ(create(&b, &x), VRP_OK) << vrp_last_error();
  // The board is in view, but the headset's pose wins: the world is the headset's.
  ASSERT_EQ(process(board_view(vrp::BoardSpec{}, camera_from_world()), &h), VRP_OK) << vrp_last_error();
  vrp_camera_pose pose{};
  pose.size = sizeof pose;
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK) << vrp_last_error();
  EXPECT_EQ(pose.tracking_state, VRP_TRACKING_TRACKING);
  EXPECT_EQ(pose.confidence, 1.0f);
  EXPECT_LT(position_error_m(isometry_of(pose), H * X), 1e-6);
  EXPECT_LT(rotation_error_deg(isometry_of(pose), H * X), 1e-4);
  float weights[1];
  vrp_prop_state s{};
  s.size = sizeof s, s.weights = weights, s.weight_capacity = 1;
  ASSERT_EQ(vrp_tracker_get_result(tracker_, 0, &s), VRP_OK);
  EXPECT_EQ(s.frame, VRP_FRAME_WORLD);

  // A caller of the first frame version (no headset_pose field) gets the board again.
  ASSERT_EQ(process(board_view(vrp::BoardSpec{}, camera_from_world()), &h, offsetof(vrp_rgbd_frame, headset_pose)), VRP_OK)
      << vrp_last_error();
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK);
  EXPECT_LT(position_error_m(isometry_of(pose), camera_from_world().inverse()), 0.002);
}

TEST_F(LocalisationAbi, WithoutABoardHeadsetPosesStillGiveTheCameraPoseAndFramesWithoutOneAreLost) {
  ASSERT_EQ(create(nullptr), VRP_OK) << vrp_last_error();
  const vrp_pose h = pose_of(isometry(0.3, {0, 0, 1}, {1, 2, 3}));
  const cv::Mat grey(480, 848, CV_8UC3, cv::Scalar(90, 90, 90));
  ASSERT_EQ(process(grey, &h), VRP_OK) << vrp_last_error();
  vrp_camera_pose pose{};
  pose.size = sizeof pose;
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK) << vrp_last_error();
  EXPECT_EQ(pose.tracking_state, VRP_TRACKING_TRACKING);
  EXPECT_NEAR(pose.position[2], 3.0, 1e-6);  // the extrinsic defaults to identity
  ASSERT_EQ(process(grey), VRP_OK);
  ASSERT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_OK);
  EXPECT_EQ(pose.tracking_state, VRP_TRACKING_LOST);
  EXPECT_NEAR(pose.position[2], 3.0, 1e-6);  // the last pose kept
}

TEST_F(LocalisationAbi, ANaNOrNonUnitHeadsetPoseIsABadFrameNamedAndCounted) {
  ASSERT_EQ(create(nullptr), VRP_OK) << vrp_last_error();
  const cv::Mat grey(480, 848, CV_8UC3, cv::Scalar(90, 90, 90));
  vrp_pose h = pose_of(Eigen::Isometry3d::Identity());
  h.position[1] = std::nanf("");
  EXPECT_EQ(process(grey, &h), VRP_ERROR_BAD_FRAME);
  EXPECT_NE(std::strstr(vrp_last_error(), "headset_pose.position is not finite"), nullptr) << vrp_last_error();
  h = pose_of(Eigen::Isometry3d::Identity());
  h.orientation[3] = 0.9f;
  EXPECT_EQ(process(grey, &h), VRP_ERROR_BAD_FRAME);
  EXPECT_NE(std::strstr(vrp_last_error(), "headset_pose.orientation is not a unit quaternion"), nullptr) << vrp_last_error();
  vrp_tracker_counts c{};
  c.size = sizeof c;
  ASSERT_EQ(vrp_tracker_get_counts(tracker_, &c), VRP_OK);
  EXPECT_EQ(c.bad, 2u);
  EXPECT_EQ(c.processed, 0u);
  vrp_camera_pose pose{};
  pose.size = sizeof pose;
  EXPECT_EQ(vrp_tracker_get_camera_pose(tracker_, &pose), VRP_ERROR_INVALID_ARGUMENT) << "a refused pose is never taken";
  vrp_tracker_destroy(tracker_);
  tracker_ = nullptr;
  vrp_pose x = pose_of(Eigen::Isometry3d::Identity());
  x.orientation[0] = 1.0f;
  EXPECT_EQ(create(nullptr, &x), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "vrp_tracker_options.headset_to_camera.orientation"), nullptr) << vrp_last_error();
}

TEST_F(LocalisationAbi, BadBoardOptionsAreNamed) {
  vrp_board_options b;
  vrp_board_options_default(&b);
  b.dictionary = "DICT_BOGUS";
  EXPECT_EQ(create(&b), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "DICT_BOGUS"), nullptr) << vrp_last_error();
  EXPECT_EQ(tracker_, nullptr);
  vrp_board_options_default(&b);
  b.marker_length_m = std::nanf("");
  EXPECT_EQ(create(&b), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "marker_length_m"), nullptr) << vrp_last_error();
  vrp_board_options_default(&b);
  b.dictionary = nullptr;
  EXPECT_EQ(create(&b), VRP_ERROR_INVALID_ARGUMENT);
  vrp_board_options_default(&b);
  b.size = 4;
  EXPECT_EQ(create(&b), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "vrp_board_options.size"), nullptr) << vrp_last_error();
}

}  // namespace
