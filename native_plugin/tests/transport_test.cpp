// Publisher -> zenoh -> subscriber through the public C ABI, in peer and in router mode.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "vrprop.h"

namespace {

using vrp::testing::endpoint_config;
using vrp::testing::free_port;
using vrp::testing::wait_for;

struct Inbox {
  std::mutex mutex;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> samples;
  std::atomic<int> drops{0};

  static void on_sample(void* ctx, const char* key, size_t key_len, const uint8_t* data, size_t size) {
    auto* self = static_cast<Inbox*>(ctx);
    std::lock_guard<std::mutex> lock(self->mutex);
    self->samples.emplace_back(std::string(key, key_len), std::vector<uint8_t>(data, data + size));
  }
  static void on_drop(void* ctx) { ++static_cast<Inbox*>(ctx)->drops; }

  size_t count() {
    std::lock_guard<std::mutex> lock(mutex);
    return samples.size();
  }
  std::vector<std::pair<std::string, std::vector<uint8_t>>> with_key(const std::string& k) {
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<std::pair<std::string, std::vector<uint8_t>>> out;
    for (auto& s : samples)
      if (s.first == k) out.push_back(s);
    return out;
  }
};

vrp_session* open_session(const std::string& config) {
  vrp_session_options o;
  vrp_session_options_default(&o);
  o.config_json5 = config.c_str();
  vrp_session* s = nullptr;
  EXPECT_EQ(vrp_session_open(&o, &s), VRP_OK) << vrp_last_error();
  return s;
}

vrp_subscriber* subscribe(vrp_session* s, Inbox* inbox, const char* key = "vrprop/**") {
  vrp_subscriber_options o;
  vrp_subscriber_options_default(&o);
  o.key_expr = key;
  o.on_sample = &Inbox::on_sample;
  o.on_drop = &Inbox::on_drop;
  o.ctx = inbox;
  vrp_subscriber* sub = nullptr;
  EXPECT_EQ(vrp_subscriber_create(s, &o, &sub), VRP_OK) << vrp_last_error();
  return sub;
}

vrp_prop_state make_state(const char* id, float* weights, uint32_t n, uint64_t capture) {
  vrp_prop_state st{};
  st.size = sizeof st;
  std::strncpy(st.prop_id, id, VRP_MAX_PROP_ID);
  st.frame = VRP_FRAME_WORLD;
  st.tracking_state = VRP_TRACKING_TRACKING;
  st.capture_time_ns = capture;
  st.position[2] = 0.5f;
  st.orientation[3] = 1.0f;
  st.confidence = 0.9f;
  st.weights = weights;
  st.weight_count = n;
  return st;
}

// Publishes three frames of two props from `pub_session` and checks what `inbox` received.
void publish_and_check(vrp_session* pub_session, Inbox& inbox) {
  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  po.rig = "lab";
  vrp_publisher* pub = nullptr;
  ASSERT_EQ(vrp_publisher_create(pub_session, &po, &pub), VRP_OK) << vrp_last_error();
  ASSERT_EQ(vrp_publisher_declare_prop(pub, "cup"), VRP_OK) << vrp_last_error();
  ASSERT_EQ(vrp_publisher_declare_prop(pub, "pizza"), VRP_OK) << vrp_last_error();
  ASSERT_TRUE(wait_for([&] {
    int32_t m = 0;
    return vrp_publisher_matching(pub, "pizza", &m) == VRP_OK && m == 1;
  })) << "no subscriber matched";

  float w[2] = {0.25f, 0.75f};
  for (uint64_t frame = 0; frame < 3; ++frame) {
    vrp_prop_state states[2] = {make_state("cup", nullptr, 0, 1000 + frame), make_state("pizza", w, 2, 1000 + frame)};
    ASSERT_EQ(vrp_publisher_publish(pub, states, 2), VRP_OK) << vrp_last_error();
  }
  ASSERT_TRUE(wait_for([&] { return inbox.count() == 9; })) << "received " << inbox.count() << " of 9";

  const auto pizza = inbox.with_key("vrprop/lab/prop/pizza/state");
  ASSERT_EQ(pizza.size(), 3u);
  float got_w[4];
  for (uint64_t i = 0; i < 3; ++i) {
    vrp_prop_state s{};
    s.size = sizeof s;
    s.weights = got_w;
    s.weight_capacity = 4;
    ASSERT_EQ(vrp_message_prop_state(pizza[i].second.data(), pizza[i].second.size(), 0, &s), VRP_OK) << vrp_last_error();
    EXPECT_STREQ(s.prop_id, "pizza");
    EXPECT_EQ(s.sequence, i);
    EXPECT_EQ(s.capture_time_ns, 1000 + i);
    EXPECT_GT(s.publish_time_ns, 0u);
    ASSERT_EQ(s.weight_count, 2u);
    EXPECT_EQ(got_w[1], 0.75f);
  }
  const auto frames = inbox.with_key("vrprop/lab/frame");
  ASSERT_EQ(frames.size(), 3u);
  vrp_message_info info{};
  info.size = sizeof info;
  ASSERT_EQ(vrp_message_parse(frames[2].second.data(), frames[2].second.size(), &info), VRP_OK);
  EXPECT_EQ(info.type, VRP_MESSAGE_FRAME_BUNDLE);
  EXPECT_EQ(info.record_count, 2u);
  EXPECT_EQ(vrp_publisher_destroy(pub), VRP_OK);
}

TEST(Transport, PeerToPeerOnLoopback) {
  const uint16_t port = free_port();
  vrp_session* sub_session = open_session(endpoint_config("peer", "listen", port));
  vrp_session* pub_session = open_session(endpoint_config("peer", "connect", port));
  ASSERT_TRUE(sub_session && pub_session);
  Inbox inbox;
  vrp_subscriber* sub = subscribe(sub_session, &inbox);
  publish_and_check(pub_session, inbox);
  EXPECT_EQ(vrp_subscriber_destroy(sub), VRP_OK);
  EXPECT_TRUE(wait_for([&] { return inbox.drops == 1; })) << "on_drop must run once";
  EXPECT_EQ(vrp_session_close(pub_session), VRP_OK);
  EXPECT_EQ(vrp_session_close(sub_session), VRP_OK);
}

TEST(Transport, ThroughAnInProcessRouter) {
  const uint16_t port = free_port();
  vrp_session* router = open_session(endpoint_config("router", "listen", port));
  vrp_session* sub_session = open_session(endpoint_config("client", "connect", port));
  vrp_session* pub_session = open_session(endpoint_config("client", "connect", port));
  ASSERT_TRUE(router && sub_session && pub_session);
  Inbox inbox;
  vrp_subscriber* sub = subscribe(sub_session, &inbox);
  publish_and_check(pub_session, inbox);
  EXPECT_EQ(vrp_subscriber_destroy(sub), VRP_OK);
  vrp_session_close(pub_session);
  vrp_session_close(sub_session);
  vrp_session_close(router);
}

TEST(Transport, DefaultConfigIsALoopbackPeerPair) {
  vrp_session_options o;
  vrp_session_options_default(&o);
  o.loopback_port = free_port();
  o.loopback_listen = 1;
  vrp_session* listener = nullptr;
  ASSERT_EQ(vrp_session_open(&o, &listener), VRP_OK) << vrp_last_error();
  o.loopback_listen = 0;
  vrp_session* connector = nullptr;
  ASSERT_EQ(vrp_session_open(&o, &connector), VRP_OK) << vrp_last_error();
  Inbox inbox;
  vrp_subscriber* sub = subscribe(connector, &inbox);
  publish_and_check(listener, inbox);
  vrp_subscriber_destroy(sub);
  vrp_session_close(connector);
  vrp_session_close(listener);
}

TEST(Transport, AnInvalidStateSendsNothingAndNamesTheField) {
  const uint16_t port = free_port();
  vrp_session* s = open_session(endpoint_config("peer", "listen", port));
  Inbox inbox;
  vrp_subscriber* sub = subscribe(s, &inbox);
  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  vrp_publisher* pub = nullptr;
  ASSERT_EQ(vrp_publisher_create(s, &po, &pub), VRP_OK);
  vrp_prop_state states[2] = {make_state("cup", nullptr, 0, 1), make_state("box", nullptr, 0, 1)};
  states[1].orientation[3] = 0.5f;
  EXPECT_EQ(vrp_publisher_publish(pub, states, 2), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "not_unit_quaternion"), nullptr) << vrp_last_error();
  states[1] = make_state("cup", nullptr, 0, 1);
  EXPECT_EQ(vrp_publisher_publish(pub, states, 2), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "appears twice"), nullptr) << vrp_last_error();
  std::strcpy(states[1].prop_id, "bad/id");
  EXPECT_EQ(vrp_publisher_publish(pub, states, 2), VRP_ERROR_INVALID_ARGUMENT);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(inbox.count(), 0u);
  vrp_publisher_destroy(pub);
  vrp_subscriber_destroy(sub);
  vrp_session_close(s);
}

TEST(Transport, BadConfigsAreReportedNotFatal) {
  vrp_session_options o;
  vrp_session_options_default(&o);
  o.config_file = "/nonexistent/zenoh.json5";
  vrp_session* s = nullptr;
  EXPECT_EQ(vrp_session_open(&o, &s), VRP_ERROR_IO);
  EXPECT_NE(std::strstr(vrp_last_error(), "/nonexistent/zenoh.json5"), nullptr) << vrp_last_error();
  o.config_file = nullptr;
  o.config_json5 = "{ mode: 'peer', oops";
  EXPECT_EQ(vrp_session_open(&o, &s), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "invalid zenoh config"), nullptr) << vrp_last_error();
  EXPECT_EQ(s, nullptr);
  o.config_json5 = nullptr;
  o.size = 4;
  EXPECT_EQ(vrp_session_open(&o, &s), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(vrp_last_error(), "vrp_session_options.size"), nullptr) << vrp_last_error();
}

TEST(Transport, AFailedCallbackSubscriberStillDropsItsContext) {
  Inbox inbox;
  vrp_subscriber_options o;
  vrp_subscriber_options_default(&o);
  o.on_sample = &Inbox::on_sample;
  o.on_drop = &Inbox::on_drop;
  o.ctx = &inbox;
  vrp_subscriber* sub = nullptr;
  EXPECT_EQ(vrp_subscriber_create(nullptr, &o, &sub), VRP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(inbox.drops, 1);
  vrp_session* s = open_session(endpoint_config("peer", "listen", free_port()));
  o.key_expr = "not//a/valid/key";
  EXPECT_EQ(vrp_subscriber_create(s, &o, &sub), VRP_ERROR_TRANSPORT);
  EXPECT_EQ(inbox.drops, 2);
  vrp_session_close(s);
}

}  // namespace

namespace {

TEST(Transport, QueueModeSubscriberIsPolledFromTheCallersThread) {
  const uint16_t port = free_port();
  vrp_session* sub_session = open_session(endpoint_config("peer", "listen", port));
  vrp_session* pub_session = open_session(endpoint_config("peer", "connect", port));
  vrp_subscriber_options o;
  vrp_subscriber_options_default(&o);
  o.key_expr = "vrprop/lab/prop/*/state";
  o.queue_capacity = 4;
  vrp_subscriber* sub = nullptr;
  ASSERT_EQ(vrp_subscriber_create(sub_session, &o, &sub), VRP_OK) << vrp_last_error();

  char key[128];
  uint8_t data[512];
  vrp_sample_info info{};
  info.size = sizeof info;
  EXPECT_EQ(vrp_subscriber_poll(sub, 0, key, sizeof key, data, sizeof data, &info), VRP_NO_SAMPLE);

  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  po.rig = "lab";
  po.publish_bundle = 0;
  vrp_publisher* pub = nullptr;
  ASSERT_EQ(vrp_publisher_create(pub_session, &po, &pub), VRP_OK);
  ASSERT_EQ(vrp_publisher_declare_prop(pub, "cup"), VRP_OK);
  ASSERT_TRUE(wait_for([&] {
    int32_t m = 0;
    return vrp_publisher_matching(pub, "cup", &m) == VRP_OK && m == 1;
  }));
  for (uint64_t i = 0; i < 10; ++i) {
    vrp_prop_state st = make_state("cup", nullptr, 0, i);
    ASSERT_EQ(vrp_publisher_publish(pub, &st, 1), VRP_OK) << vrp_last_error();
  }
  // A buffer too small keeps the sample and says what it needs.
  ASSERT_EQ(vrp_subscriber_poll(sub, 5000, key, 4, data, sizeof data, &info), VRP_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(info.key_length, std::strlen("vrprop/lab/prop/cup/state"));
  // Capacity 4: the 6 oldest of 10 were dropped, the newest 4 remain, oldest first.
  ASSERT_TRUE(wait_for([&] {
    vrp_sample_info peek{};
    peek.size = sizeof peek;
    vrp_subscriber_poll(sub, 0, key, 4, data, sizeof data, &peek);
    return peek.dropped == 6;
  }));
  std::vector<uint64_t> captures;
  while (vrp_subscriber_poll(sub, 100, key, sizeof key, data, sizeof data, &info) == VRP_OK) {
    EXPECT_STREQ(key, "vrprop/lab/prop/cup/state");
    vrp_prop_state s{};
    s.size = sizeof s;
    ASSERT_EQ(vrp_message_prop_state(data, info.data_length, 0, &s), VRP_OK);
    captures.push_back(s.capture_time_ns);
    EXPECT_GT(info.received_time_ns, 0);
  }
  EXPECT_EQ(captures, (std::vector<uint64_t>{6, 7, 8, 9}));
  EXPECT_EQ(info.dropped, 6u);
  vrp_publisher_destroy(pub);
  EXPECT_EQ(vrp_subscriber_destroy(sub), VRP_OK);
  vrp_session_close(pub_session);
  vrp_session_close(sub_session);
}

}  // namespace
