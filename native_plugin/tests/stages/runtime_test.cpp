// The tracker's runtime through the C ABI: async mode (a queue of one, the newest frame wins,
// drops counted, the same results as tracking in the call) and publishing from the tracker.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "golden.hpp"
#include "../test_support.hpp"
#include "vrprop.h"

namespace {

using vrp::testing::endpoint_config;
using vrp::testing::free_port;
using vrp::testing::wait_for;

struct GoldenFrame {
  cv::Mat bgr, depth_mm;
  vrp_rgbd_frame view(uint64_t capture_time_ns) const {
    vrp_rgbd_frame f{};
    f.size = sizeof f;
    f.width = static_cast<uint32_t>(bgr.cols), f.height = static_cast<uint32_t>(bgr.rows);
    f.color = bgr.data, f.color_format = VRP_PIXEL_BGR8, f.color_stride = static_cast<uint32_t>(bgr.step[0]);
    f.depth = depth_mm.data, f.depth_format = VRP_DEPTH_U16, f.depth_stride = static_cast<uint32_t>(depth_mm.step[0]);
    f.depth_scale = vrp::golden::kDepthScale;
    f.capture_time_ns = capture_time_ns;
    return f;
  }
};

GoldenFrame box_frame() {
  for (const auto& p : vrp::golden::props())
    if (p.name == "box") {
      const auto& f = p.doc.at("frames").at(0);
      return {vrp::golden::image(p, f, "color"), vrp::golden::image(p, f, "depth")};
    }
  throw std::runtime_error("no golden box frames");
}

class Runtime : public ::testing::Test {
 protected:
  vrp_tracker* create(bool async, vrp_publisher* publisher = nullptr) {
    vrp_tracker_options o;
    vrp_tracker_options_default(&o);
    o.bundle_paths = &path_, o.bundle_count = 1;
    o.async_mode = async ? 1 : 0;
    o.publisher = publisher;
    vrp_tracker* t = nullptr;
    EXPECT_EQ(vrp_tracker_create(&o, &t), VRP_OK) << vrp_last_error();
    return t;
  }
  static vrp_tracker_counts counts(vrp_tracker* t) {
    vrp_tracker_counts c{};
    c.size = sizeof c;
    EXPECT_EQ(vrp_tracker_get_counts(t, &c), VRP_OK) << vrp_last_error();
    return c;
  }
  static vrp_prop_state result(vrp_tracker* t) {
    vrp_prop_state s{};
    s.size = sizeof s;
    EXPECT_EQ(vrp_tracker_get_result(t, 0, &s), VRP_OK) << vrp_last_error();
    return s;
  }
  std::string box_ = vrp::golden::bundle_folder("box");
  const char* path_ = box_.c_str();
  GoldenFrame frame_ = box_frame();
};

TEST_F(Runtime, AsyncModeGivesWhatTrackingInTheCallGives) {
  vrp_tracker* sync = create(false);
  vrp_tracker* async = create(true);
  const vrp_rgbd_frame f = frame_.view(7);
  ASSERT_EQ(vrp_tracker_process_frame(sync, &f), VRP_OK) << vrp_last_error();
  EXPECT_EQ(result(async).tracking_state, VRP_TRACKING_LOST);  // nothing tracked yet
  ASSERT_EQ(vrp_tracker_process_frame(async, &f), VRP_OK) << vrp_last_error();
  ASSERT_TRUE(wait_for([&] { return counts(async).processed == 1; }, std::chrono::seconds(60)));
  const vrp_prop_state a = result(sync), b = result(async);
  EXPECT_EQ(a.tracking_state, VRP_TRACKING_TRACKING);
  EXPECT_EQ(b.tracking_state, a.tracking_state);
  EXPECT_EQ(b.capture_time_ns, 7u);
  for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(b.position[i], a.position[i]);
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(b.orientation[i], a.orientation[i]);
  EXPECT_EQ(vrp_tracker_destroy(async), VRP_OK);
  EXPECT_EQ(vrp_tracker_destroy(sync), VRP_OK);
}

TEST_F(Runtime, PropsTrackedOnSeveralThreadsGiveWhatOneThreadGives) {
  const std::vector<std::string> folders = {box_, vrp::golden::bundle_folder("cup"), vrp::golden::bundle_folder("pizza"),
                                            vrp::golden::bundle_folder("sponge")};
  std::vector<const char*> paths;
  for (const std::string& f : folders) paths.push_back(f.c_str());
  const auto make = [&](uint32_t threads) {
    vrp_tracker_options o;
    vrp_tracker_options_default(&o);
    o.bundle_paths = paths.data(), o.bundle_count = static_cast<uint32_t>(paths.size());
    o.prop_threads = threads;
    vrp_tracker* t = nullptr;
    EXPECT_EQ(vrp_tracker_create(&o, &t), VRP_OK) << vrp_last_error();
    return t;
  };
  vrp_tracker* one = make(1);
  vrp_tracker* four = make(4);
  ASSERT_TRUE(one && four);
  for (uint64_t frame = 0; frame < 2; ++frame) {
    const vrp_rgbd_frame f = frame_.view(frame);
    ASSERT_EQ(vrp_tracker_process_frame(one, &f), VRP_OK) << vrp_last_error();
    ASSERT_EQ(vrp_tracker_process_frame(four, &f), VRP_OK) << vrp_last_error();
    for (uint32_t i = 0; i < paths.size(); ++i) {
      float wa[8], wb[8];
      vrp_prop_state a{}, b{};
      a.size = b.size = sizeof a;
      a.weights = wa, b.weights = wb, a.weight_capacity = b.weight_capacity = 8;
      ASSERT_EQ(vrp_tracker_get_result(one, i, &a), VRP_OK) << vrp_last_error();
      ASSERT_EQ(vrp_tracker_get_result(four, i, &b), VRP_OK) << vrp_last_error();
      EXPECT_EQ(a.tracking_state, b.tracking_state) << "prop " << i;
      EXPECT_EQ(std::memcmp(a.position, b.position, sizeof a.position), 0) << "prop " << i;
      EXPECT_EQ(std::memcmp(a.orientation, b.orientation, sizeof a.orientation), 0) << "prop " << i;
      EXPECT_EQ(a.confidence, b.confidence) << "prop " << i;
      ASSERT_EQ(a.weight_count, b.weight_count);
      EXPECT_EQ(std::memcmp(wa, wb, sizeof(float) * a.weight_count), 0) << "prop " << i;
    }
  }
  vrp_prop_state box{};
  box.size = sizeof box;
  ASSERT_EQ(vrp_tracker_get_result(four, 0, &box), VRP_OK) << vrp_last_error();
  EXPECT_EQ(box.tracking_state, VRP_TRACKING_TRACKING);  // the frame's prop found with the others in the tracker
  EXPECT_EQ(vrp_tracker_destroy(four), VRP_OK);
  EXPECT_EQ(vrp_tracker_destroy(one), VRP_OK);
}

TEST_F(Runtime, FramesFasterThanTheTrackerReplaceEachOtherAndAreCounted) {
  vrp_tracker* t = create(true);
  constexpr uint64_t kFrames = 6;
  for (uint64_t i = 1; i <= kFrames; ++i) {
    const vrp_rgbd_frame f = frame_.view(i);
    ASSERT_EQ(vrp_tracker_process_frame(t, &f), VRP_OK) << vrp_last_error();  // returns at once
  }
  ASSERT_TRUE(wait_for([&] { const auto c = counts(t); return c.processed + c.dropped == kFrames; },
                       std::chrono::seconds(60)));
  const vrp_tracker_counts c = counts(t);
  EXPECT_GE(c.dropped, 1u);  // a frame takes tens of ms: six given at once cannot all be tracked
  EXPECT_EQ(c.worker_errors, 0u);
  EXPECT_EQ(result(t).capture_time_ns, kFrames);  // the newest frame won
  EXPECT_EQ(vrp_tracker_destroy(t), VRP_OK);
}

TEST_F(Runtime, DestroyingWhileTheWorkerTracksWaitsForIt) {
  vrp_tracker* t = create(true);
  const vrp_rgbd_frame f = frame_.view(1);
  ASSERT_EQ(vrp_tracker_process_frame(t, &f), VRP_OK);
  EXPECT_EQ(vrp_tracker_destroy(t), VRP_OK);
}

TEST_F(Runtime, BadFramesAreRefusedInTheCallInAsyncModeToo) {
  vrp_tracker* t = create(true);
  vrp_rgbd_frame f = frame_.view(1);
  f.color = nullptr;
  EXPECT_EQ(vrp_tracker_process_frame(t, &f), VRP_ERROR_BAD_FRAME);
  EXPECT_EQ(counts(t).bad, 1u);
  EXPECT_EQ(counts(t).processed, 0u);
  EXPECT_EQ(vrp_tracker_destroy(t), VRP_OK);
}

struct Received {
  std::mutex mutex;
  std::vector<std::string> keys;
  static void on_sample(void* ctx, const char* key, size_t key_len, const uint8_t*, size_t) {
    auto* self = static_cast<Received*>(ctx);
    std::lock_guard<std::mutex> lock(self->mutex);
    self->keys.emplace_back(key, key_len);
  }
  size_t count(const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex);
    return static_cast<size_t>(std::count(keys.begin(), keys.end(), key));
  }
};

TEST_F(Runtime, ATrackerWithAPublisherPublishesEveryTrackedFrame) {
  const uint16_t port = free_port();
  const std::string listen = endpoint_config("peer", "listen", port), connect = endpoint_config("peer", "connect", port);
  vrp_session_options so;
  vrp_session_options_default(&so);
  so.config_json5 = listen.c_str();
  vrp_session* sub_session = nullptr;
  ASSERT_EQ(vrp_session_open(&so, &sub_session), VRP_OK) << vrp_last_error();
  so.config_json5 = connect.c_str();
  vrp_session* pub_session = nullptr;
  ASSERT_EQ(vrp_session_open(&so, &pub_session), VRP_OK) << vrp_last_error();
  Received received;
  vrp_subscriber_options sub_o;
  vrp_subscriber_options_default(&sub_o);
  sub_o.on_sample = &Received::on_sample, sub_o.ctx = &received;
  vrp_subscriber* sub = nullptr;
  ASSERT_EQ(vrp_subscriber_create(sub_session, &sub_o, &sub), VRP_OK) << vrp_last_error();
  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  po.rig = "rt";
  vrp_publisher* pub = nullptr;
  ASSERT_EQ(vrp_publisher_create(pub_session, &po, &pub), VRP_OK) << vrp_last_error();
  vrp_tracker* t = create(true, pub);  // declares the prop on the publisher
  int32_t matching = 0;
  ASSERT_TRUE(wait_for([&] { return vrp_publisher_matching(pub, "box", &matching) == VRP_OK && matching; }));
  for (uint64_t i = 1; i <= 2; ++i) {
    const vrp_rgbd_frame f = frame_.view(i);
    ASSERT_EQ(vrp_tracker_process_frame(t, &f), VRP_OK);
    ASSERT_TRUE(wait_for([&] { return counts(t).processed == i; }, std::chrono::seconds(60)));
  }
  EXPECT_TRUE(wait_for([&] { return received.count("vrprop/rt/prop/box/state") == 2 && received.count("vrprop/rt/frame") == 2; }))
      << received.count("vrprop/rt/prop/box/state") << " states";
  EXPECT_EQ(received.count("vrprop/rt/camera/pose"), 0u);  // no board, no camera pose
  EXPECT_EQ(counts(t).publish_errors, 0u);
  EXPECT_EQ(vrp_tracker_destroy(t), VRP_OK);
  EXPECT_EQ(vrp_publisher_destroy(pub), VRP_OK);
  EXPECT_EQ(vrp_subscriber_destroy(sub), VRP_OK);
  EXPECT_EQ(vrp_session_close(pub_session), VRP_OK);
  EXPECT_EQ(vrp_session_close(sub_session), VRP_OK);
}

}  // namespace
