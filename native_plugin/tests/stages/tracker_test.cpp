// The tracker through its C ABI (vrprop.h): the golden frames tracked end to end as the Python
// reference tracked them; every kind of bad input is a status with a message, counted, and the
// next good frame tracks again; structs of their first version's size are accepted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "golden.hpp"
#include "vrprop.h"

namespace vrp {
namespace {

// The stages are held to 0.5 mm / 0.2 deg with the reference's own surface samples (refine_test);
// end to end the tracker draws its own, which moved the fits by up to 0.65 mm / 0.31 deg.
constexpr double kPoseRmsM = 0.002;
constexpr double kAgreementTolerance = 0.02;  // the confidence (agreement) of the reference, 0-1
constexpr double kPoseDeg = 1.0;

struct Frame {
  cv::Mat bgr, depth_mm;
  vrp_rgbd_frame view() const {
    vrp_rgbd_frame f{};
    f.size = sizeof f;
    f.width = static_cast<uint32_t>(bgr.cols), f.height = static_cast<uint32_t>(bgr.rows);
    f.color = bgr.data, f.color_format = VRP_PIXEL_BGR8, f.color_stride = static_cast<uint32_t>(bgr.step[0]);
    f.depth = depth_mm.data, f.depth_format = VRP_DEPTH_U16, f.depth_stride = static_cast<uint32_t>(depth_mm.step[0]);
    f.depth_scale = golden::kDepthScale;
    f.capture_time_ns = 42;
    return f;
  }
};

Frame golden_frame(const golden::Prop& p, size_t i) {
  const auto& f = p.doc.at("frames").at(i);
  return {golden::image(p, f, "color"), golden::image(p, f, "depth")};
}

// How far the native tracker may be from the golden frames' segmentation.
struct GoldenTolerance {
  double pixel_share = 0;  // of the segmented pixels
  int crop_px = 0;         // of the crop box's corner and side
};

class TrackerAbi : public ::testing::Test {
 protected:
  void create(const std::vector<std::string>& bundles, int32_t expect = VRP_OK) {
    paths_.clear();
    for (const auto& b : bundles) paths_.push_back(b.c_str());
    vrp_tracker_options o;
    vrp_tracker_options_default(&o);
    o.bundle_paths = paths_.data();
    o.bundle_count = static_cast<uint32_t>(paths_.size());
    ASSERT_EQ(vrp_tracker_create(&o, &tracker_), expect) << vrp_last_error();
  }
  void TearDown() override { EXPECT_EQ(vrp_tracker_destroy(tracker_), VRP_OK); }

  vrp_prop_state result(uint32_t index, std::vector<float>& weights) {
    weights.assign(VRP_MAX_WEIGHTS, -1.0f);
    vrp_prop_state s{};
    s.size = sizeof s, s.weights = weights.data(), s.weight_capacity = VRP_MAX_WEIGHTS;
    EXPECT_EQ(vrp_tracker_get_result(tracker_, index, &s), VRP_OK) << vrp_last_error();
    weights.resize(s.weight_count);
    return s;
  }

  // Each prop's golden frames tracked in order match what the reference computed (within `tolerance`).
  void expect_tracked_as_reference(const std::vector<golden::Prop>& props, GoldenTolerance tolerance);

  std::vector<const char*> paths_;
  vrp_tracker* tracker_ = nullptr;
};

Pose pose_of(const vrp_prop_state& s, const std::vector<float>& w) {
  Pose p;
  p.R = Eigen::Quaterniond(s.orientation[3], s.orientation[0], s.orientation[1], s.orientation[2]).toRotationMatrix();
  p.t = Eigen::Vector3d(s.position[0], s.position[1], s.position[2]);
  p.weights = w;
  return p;
}

void TrackerAbi::expect_tracked_as_reference(const std::vector<golden::Prop>& props, GoldenTolerance tolerance) {
  ASSERT_FALSE(props.empty());
  for (const auto& p : props) {
    const std::string folder = golden::bundle_folder(p.name);
    create({folder});
    const PropModel model = load_bundle(folder).model;
    for (size_t i = 0; i < p.doc.at("frames").size(); ++i) {
      const auto& expected = p.doc.at("frames").at(i).at("refine");
      ASSERT_FALSE(expected.is_null()) << p.name << ": the golden frames are all refined";
      const Frame frame = golden_frame(p, i);
      const vrp_rgbd_frame view = frame.view();
      ASSERT_EQ(vrp_tracker_process_frame(tracker_, &view), VRP_OK) << vrp_last_error();
      std::vector<float> w;
      const vrp_prop_state s = result(0, w);
      EXPECT_STREQ(s.prop_id, p.name.c_str());
      EXPECT_EQ(s.tracking_state, VRP_TRACKING_TRACKING);
      EXPECT_EQ(s.frame, VRP_FRAME_CAMERA);
      EXPECT_EQ(s.capture_time_ns, 42u);
      // The silhouettes differ by OpenCV version at borders.
      EXPECT_NEAR(s.confidence, p.doc.at("frames").at(i).at("agreement").get<double>(), kAgreementTolerance)
          << p.name << " frame " << i;
      const Pose want = golden::pose(expected.at("taken"));   // the refinement's result, or a tie agreeing better
      const Pose got = pose_of(s, w);
      EXPECT_LT(golden::rms_vertex_m(model, got, want), kPoseRmsM) << p.name << " frame " << i;
      EXPECT_LT(golden::rotation_deg(got.R, want.R), kPoseDeg) << p.name << " frame " << i;
      vrp_prop_detection d{};
      d.size = sizeof d;
      ASSERT_EQ(vrp_tracker_get_detection(tracker_, 0, &d), VRP_OK);
      const auto& f = p.doc.at("frames").at(i);
      const int pixels = f.at("segmented_pixels").get<int>();
      EXPECT_NEAR(static_cast<int>(d.segmented_pixels), pixels, tolerance.pixel_share * pixels) << p.name << " frame " << i;
      const std::vector<int> crop = f.at("crop_box").get<std::vector<int>>();
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(d.crop[c], crop[static_cast<size_t>(c)], tolerance.crop_px) << p.name << " frame " << i;
      EXPECT_EQ(d.refined, 1);
      EXPECT_EQ(static_cast<int>(d.candidates), f.at("candidates").get<int>()) << p.name << " frame " << i;
      vrp_tracker_timings t{};
      t.size = sizeof t;
      ASSERT_EQ(vrp_tracker_get_timings(tracker_, 0, &t), VRP_OK);
      EXPECT_GT(t.total_us, 0.0f);
      EXPECT_GE(t.total_us, t.segment_us + t.network_us);
    }
    ASSERT_EQ(vrp_tracker_destroy(tracker_), VRP_OK);
    tracker_ = nullptr;
  }
}

TEST_F(TrackerAbi, GoldenFramesAreTrackedAsTheReferenceTrackedThem) {
  expect_tracked_as_reference(golden::props(), GoldenTolerance{});
}

// Blocks of the box's colours rest against it: its region is a part of a larger one, trimmed to
// the fitted box's surroundings; the trim follows the fitted silhouette, which the native fit
// moves by a fraction of a millimetre, so a few pixels at its edge may go either way.
// One prop a test, so that a sharded run shares out the suite's longest frames.
class TrackerAbiAmongClutter : public TrackerAbi, public ::testing::WithParamInterface<std::string> {};

TEST_P(TrackerAbiAmongClutter, GoldenFramesAreTrackedAsTheReferenceTrackedThem) {
  expect_tracked_as_reference({golden::prop(VRP_TEST_CLUTTER_DIR, GetParam())}, GoldenTolerance{0.01, 2});
}

INSTANTIATE_TEST_SUITE_P(Clutter, TrackerAbiAmongClutter, ::testing::ValuesIn(golden::prop_names(VRP_TEST_CLUTTER_DIR)),
                         [](const ::testing::TestParamInfo<std::string>& prop) { return prop.param; });

// The box among clutter acquired by a fit agreeing 0.49: the regions a wider search adds are fitted
// too (as many candidates as the reference fitted) and none is taken, as the reference took none.
TEST_F(TrackerAbi, GoldenFramesWhereAnAcquisitionSearchesWiderAreTrackedAsTheReferenceTrackedThem) {
  expect_tracked_as_reference(golden::props(VRP_TEST_WIDER_DIR), GoldenTolerance{0.01, 2});
}

// The refinement's best depth fit is a wrong pose (a deep fold read as shallow, turned 43 degrees);
// a tie that agrees better with the region is taken, as the reference took it.
TEST_F(TrackerAbi, GoldenFramesWhereATieAgreesBetterAreTrackedAsTheReferenceTrackedThem) {
  const std::vector<golden::Prop> props = golden::props(VRP_TEST_TIES_DIR);
  int taken = 0;
  for (const auto& p : props)
    for (const auto& f : p.doc.at("frames"))
      taken += f.at("refine").at("taken").at("R") != f.at("refine").at("result").at("R");
  ASSERT_GT(taken, 0) << "no golden frame takes a tie";
  expect_tracked_as_reference(props, GoldenTolerance{});
}

TEST_F(TrackerAbi, BadFramesAreRefusedCountedAndTheNextGoodFrameTracks) {
  const auto props = golden::props();
  ASSERT_FALSE(props.empty());
  create({golden::bundle_folder(props[0].name)});
  const Frame frame = golden_frame(props[0], 0);
  const vrp_rgbd_frame good = frame.view();
  struct Case { const char* what; vrp_rgbd_frame f; const char* message; };
  std::vector<Case> cases;
  auto add = [&](const char* what, const char* message, auto change) { vrp_rgbd_frame f = good; change(f); cases.push_back({what, f, message}); };
  add("no colour", "color is NULL", [](vrp_rgbd_frame& f) { f.color = nullptr; });
  add("no depth", "depth is NULL", [](vrp_rgbd_frame& f) { f.depth = nullptr; });
  add("unknown pixel format", "color_format 7", [](vrp_rgbd_frame& f) { f.color_format = 7; });
  add("unknown depth format", "depth_format 9", [](vrp_rgbd_frame& f) { f.depth_format = 9; });
  add("colour stride below a row", "color_stride", [](vrp_rgbd_frame& f) { f.color_stride = f.width; });
  add("depth stride below a row", "depth_stride", [](vrp_rgbd_frame& f) { f.depth_stride = f.width; });
  add("other size than the intrinsics", "the tracker's intrinsics are 848x480", [](vrp_rgbd_frame& f) { f.width = 640; });
  add("no depth scale", "depth_scale", [](vrp_rgbd_frame& f) { f.depth_scale = 0; });
  for (const Case& c : cases) {
    EXPECT_EQ(vrp_tracker_process_frame(tracker_, &c.f), VRP_ERROR_BAD_FRAME) << c.what;
    EXPECT_NE(std::strstr(vrp_last_error(), c.message), nullptr) << c.what << ": " << vrp_last_error();
  }
  vrp_rgbd_frame small = good;
  small.size = 4;
  EXPECT_EQ(vrp_tracker_process_frame(tracker_, &small), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(vrp_tracker_process_frame(tracker_, nullptr), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(vrp_tracker_process_frame(nullptr, &good), VRP_ERROR_INVALID_ARGUMENT);
  uint64_t bad = 0;
  ASSERT_EQ(vrp_tracker_bad_frames(tracker_, &bad), VRP_OK);
  EXPECT_EQ(bad, cases.size());
  ASSERT_EQ(vrp_tracker_process_frame(tracker_, &good), VRP_OK) << vrp_last_error();
  std::vector<float> w;
  EXPECT_EQ(result(0, w).tracking_state, VRP_TRACKING_TRACKING);
}

TEST_F(TrackerAbi, DepthWithoutMeasurementsOrNaNNeitherCrashesNorPlacesTheProp) {
  const auto props = golden::props();
  create({golden::bundle_folder(props[0].name)});
  Frame frame = golden_frame(props[0], 0);
  cv::Mat zeros = cv::Mat::zeros(frame.bgr.size(), CV_32F);
  cv::Mat nan(frame.bgr.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  cv::Mat negative(frame.bgr.size(), CV_32F, cv::Scalar(-1.0f));
  for (const cv::Mat* depth : {&zeros, &nan, &negative}) {
    vrp_rgbd_frame f = frame.view();
    f.depth = depth->data, f.depth_format = VRP_DEPTH_F32, f.depth_stride = static_cast<uint32_t>(depth->step[0]);
    ASSERT_EQ(vrp_tracker_process_frame(tracker_, &f), VRP_OK) << vrp_last_error();
    std::vector<float> w;
    const vrp_prop_state s = result(0, w);
    EXPECT_EQ(s.tracking_state, VRP_TRACKING_LOST);
    EXPECT_EQ(s.confidence, 0.0f);
  }
  const vrp_rgbd_frame good = frame.view();
  ASSERT_EQ(vrp_tracker_process_frame(tracker_, &good), VRP_OK);
  std::vector<float> w;
  EXPECT_EQ(result(0, w).tracking_state, VRP_TRACKING_TRACKING);
}

TEST_F(TrackerAbi, AFrameWithoutThePropIsLost) {
  const auto props = golden::props();
  create({golden::bundle_folder(props[0].name)});
  const cv::Mat grey(480, 848, CV_8UC3, cv::Scalar(90, 90, 90));
  const cv::Mat depth(480, 848, CV_16U, cv::Scalar(1500));
  const Frame frame{grey, depth};
  const vrp_rgbd_frame f = frame.view();
  ASSERT_EQ(vrp_tracker_process_frame(tracker_, &f), VRP_OK);
  std::vector<float> w;
  EXPECT_EQ(result(0, w).tracking_state, VRP_TRACKING_LOST);
  vrp_prop_detection d{};
  d.size = sizeof d;
  ASSERT_EQ(vrp_tracker_get_detection(tracker_, 0, &d), VRP_OK);
  EXPECT_EQ(d.segmented_pixels, 0u);
}

TEST_F(TrackerAbi, WeightBufferTooSmallIsTheTwoCallIdiom) {
  create({golden::bundle_folder("pizza")});
  float one = 0;
  vrp_prop_state s{};
  s.size = sizeof s, s.weights = &one, s.weight_capacity = 1;
  EXPECT_EQ(vrp_tracker_get_result(tracker_, 0, &s), VRP_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(s.weight_count, 2u);
  EXPECT_EQ(vrp_tracker_get_result(tracker_, 1, &s), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "the tracker has 1 props"), nullptr) << vrp_last_error();
}

// A bundle folder made from a shipped one, then broken.
std::string broken_bundle(const std::string& name, const std::function<void(const std::filesystem::path&)>& damage) {
  const auto dir = std::filesystem::temp_directory_path() / ("vrprop-bad-bundle-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::copy(golden::bundle_folder("box"), dir);
  damage(dir);
  return dir.string();
}

void write(const std::filesystem::path& file, const std::string& text) { std::ofstream(file) << text; }

TEST_F(TrackerAbi, BadBundlesAreRefusedWithTheFileAndField) {
  struct Case { std::string folder; const char* message; };
  const std::vector<Case> cases = {
      {"/nonexistent/prop", "prop.json: missing"},
      {broken_bundle("json", [](auto d) { write(d / "prop.json", "{not json"); }), "prop.json: not valid JSON"},
      {broken_bundle("mesh", [](auto d) { std::filesystem::remove(d / "mesh.glb"); }), "mesh.glb: missing"},
      {broken_bundle("glb", [](auto d) { write(d / "mesh.glb", "garbage bytes, not a glb"); }), "not a glTF binary"},
      {broken_bundle("model", [](auto d) { std::filesystem::remove(d / "model.onnx"); }), "model.onnx: missing"},
      {broken_bundle("onnx", [](auto d) { write(d / "model.onnx", "not a model"); }), "ONNX Runtime cannot load it"},
      {broken_bundle("shape", [](auto d) { std::filesystem::copy_file(golden::bundle_folder("pizza") + "/model.onnx", d / "model.onnx",
                                                                      std::filesystem::copy_options::overwrite_existing); }),
       "output shape"},
  };
  for (const Case& c : cases) {
    const char* path = c.folder.c_str();
    vrp_tracker_options o;
    vrp_tracker_options_default(&o);
    o.bundle_paths = &path, o.bundle_count = 1;
    vrp_tracker* t = nullptr;
    const int32_t status = vrp_tracker_create(&o, &t);
    EXPECT_TRUE(status == VRP_ERROR_BAD_BUNDLE || status == VRP_ERROR_INFERENCE) << c.folder << ": " << vrp_status_string(status);
    EXPECT_EQ(t, nullptr);
    EXPECT_NE(std::strstr(vrp_last_error(), c.message), nullptr) << c.folder << ": " << vrp_last_error();
  }
}

TEST_F(TrackerAbi, OptionsAreCheckedAndNullsRefused) {
  vrp_tracker_options o;
  vrp_tracker_options_default(&o);
  EXPECT_EQ(vrp_tracker_create(&o, &tracker_), VRP_ERROR_INVALID_ARGUMENT);  // no bundles
  EXPECT_NE(std::strstr(vrp_last_error(), "bundle_paths"), nullptr) << vrp_last_error();
  EXPECT_EQ(vrp_tracker_create(nullptr, &tracker_), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(vrp_tracker_create(&o, nullptr), VRP_ERROR_INVALID_ARGUMENT);
  o.api_version = VRP_MAKE_VERSION(9, 0, 0);
  EXPECT_EQ(vrp_tracker_create(&o, &tracker_), VRP_ERROR_VERSION_MISMATCH);
  vrp_tracker_options_default(&o);
  o.intrinsics.fx = 0;
  const std::string box = golden::bundle_folder("box");
  const char* path = box.c_str();
  o.bundle_paths = &path, o.bundle_count = 1;
  EXPECT_EQ(vrp_tracker_create(&o, &tracker_), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "intrinsics"), nullptr) << vrp_last_error();
  uint32_t count = 0;
  EXPECT_EQ(vrp_tracker_prop_count(nullptr, &count), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(tracker_, nullptr);
}

// The first version of each struct ends at these fields; callers built against it pass its size.
TEST_F(TrackerAbi, StructsOfTheirFirstVersionsSizeAreAccepted) {
  const std::string box = golden::bundle_folder("box");
  const char* path = box.c_str();
  vrp_tracker_options o;
  vrp_tracker_options_default(&o);
  o.bundle_paths = &path, o.bundle_count = 1;
  o.size = static_cast<uint32_t>(offsetof(vrp_tracker_options, roi_pad) + sizeof o.roi_pad);
  ASSERT_EQ(vrp_tracker_create(&o, &tracker_), VRP_OK) << vrp_last_error();
  o.size = static_cast<uint32_t>(offsetof(vrp_tracker_options, roi_pad));
  vrp_tracker* other = nullptr;
  EXPECT_EQ(vrp_tracker_create(&o, &other), VRP_ERROR_INVALID_ARGUMENT);

  const auto props = golden::props();
  const Frame frame = golden_frame(props[0], 0);
  vrp_rgbd_frame f = frame.view();
  f.size = static_cast<uint32_t>(offsetof(vrp_rgbd_frame, capture_time_ns) + sizeof f.capture_time_ns);
  EXPECT_EQ(vrp_tracker_process_frame(tracker_, &f), VRP_OK) << vrp_last_error();

  vrp_tracker_timings t{};
  t.size = static_cast<uint32_t>(offsetof(vrp_tracker_timings, total_us) + sizeof t.total_us);
  EXPECT_EQ(vrp_tracker_get_timings(tracker_, 0, &t), VRP_OK) << vrp_last_error();
  vrp_prop_detection d{};
  d.size = static_cast<uint32_t>(offsetof(vrp_prop_detection, depth_points) + sizeof d.depth_points);
  EXPECT_EQ(vrp_tracker_get_detection(tracker_, 0, &d), VRP_OK) << vrp_last_error();
  vrp_prop_state s{};
  s.size = static_cast<uint32_t>(offsetof(vrp_prop_state, weight_count) + sizeof s.weight_count);
  EXPECT_EQ(vrp_tracker_get_result(tracker_, 0, &s), VRP_OK) << vrp_last_error();
  d.size = 8;
  EXPECT_EQ(vrp_tracker_get_detection(tracker_, 0, &d), VRP_ERROR_INVALID_ARGUMENT);
}

// A caller built against the first version of vrp_tracker_options gets the defaults of its fields
// only: nothing past its struct is written (what an appended field would overwrite there is kept).
TEST_F(TrackerAbi, OptionsInitWritesOnlyTheCallersVersionOfTheStruct) {
  constexpr size_t first = offsetof(vrp_tracker_options, roi_pad) + sizeof(uint32_t);
  constexpr uint8_t kCanary = 0xA5;
  std::vector<uint8_t> memory(sizeof(vrp_tracker_options) + 16, kCanary);
  auto* o = reinterpret_cast<vrp_tracker_options*>(memory.data());
  ASSERT_EQ(vrp_tracker_options_init(o, static_cast<uint32_t>(first)), VRP_OK) << vrp_last_error();
  EXPECT_EQ(o->size, first);
  EXPECT_EQ(o->api_version, static_cast<uint32_t>(VRP_API_VERSION));
  EXPECT_EQ(o->roi_pad, 8u);
  for (size_t i = first; i < memory.size(); ++i) ASSERT_EQ(memory[i], kCanary) << "byte " << i << " written";
  // Given room for more, the library's own version, its size said.
  ASSERT_EQ(vrp_tracker_options_init(o, static_cast<uint32_t>(memory.size())), VRP_OK);
  EXPECT_EQ(o->size, sizeof(vrp_tracker_options));
  vrp_tracker_options defaults;
  vrp_tracker_options_default(&defaults);
  EXPECT_EQ(std::memcmp(o, &defaults, sizeof defaults), 0);
  // Smaller than the first version, or NULL: an error naming the struct.
  EXPECT_EQ(vrp_tracker_options_init(o, static_cast<uint32_t>(first - 4)), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "vrp_tracker_options.size"), nullptr) << vrp_last_error();
  EXPECT_EQ(vrp_tracker_options_init(nullptr, sizeof(vrp_tracker_options)), VRP_ERROR_INVALID_ARGUMENT);
  vrp_board_options b;
  EXPECT_EQ(vrp_board_options_init(&b, 4), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "vrp_board_options.size"), nullptr) << vrp_last_error();
}

}  // namespace
}  // namespace vrp
