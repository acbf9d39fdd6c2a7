// vrp_message_*: the codec as C clients see it.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "vrprop.h"

namespace {

std::vector<uint8_t> vector_bytes(const char* name) {
  std::ifstream f(std::filesystem::path(VRP_TEST_VECTORS_DIR) / (std::string(name) + ".bin"), std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(MessageAbi, DecodesAPropStateWithTheTwoCallIdiom) {
  const auto m = vector_bytes("prop_state_two_weights_camera_frame");
  vrp_prop_state s{};
  s.size = sizeof s;
  EXPECT_EQ(vrp_message_prop_state(m.data(), m.size(), 0, &s), VRP_ERROR_BUFFER_TOO_SMALL);
  ASSERT_EQ(s.weight_count, 2u);
  std::vector<float> w(s.weight_count);
  s.weights = w.data();
  s.weight_capacity = static_cast<uint32_t>(w.size());
  ASSERT_EQ(vrp_message_prop_state(m.data(), m.size(), 0, &s), VRP_OK) << vrp_last_error();
  EXPECT_STREQ(s.prop_id, "pizza");
  EXPECT_EQ(s.frame, VRP_FRAME_CAMERA);
  EXPECT_EQ(s.sequence, 7u);
  EXPECT_EQ(w[0], 0.5f);
  EXPECT_EQ(w[1], 0.25f);
}

TEST(MessageAbi, ParseReportsTypeAndRecordCount) {
  const auto m = vector_bytes("frame_bundle_three");
  vrp_message_info info{};
  info.size = sizeof info;
  ASSERT_EQ(vrp_message_parse(m.data(), m.size(), &info), VRP_OK);
  EXPECT_EQ(info.type, VRP_MESSAGE_FRAME_BUNDLE);
  EXPECT_EQ(info.record_count, 3u);
  vrp_prop_state s{};
  s.size = sizeof s;
  EXPECT_EQ(vrp_message_prop_state(m.data(), m.size(), 3, &s), VRP_ERROR_INVALID_ARGUMENT);
}

TEST(MessageAbi, DecodesACameraPose) {
  const auto m = vector_bytes("camera_pose");
  vrp_camera_pose c{};
  c.size = sizeof c;
  ASSERT_EQ(vrp_message_camera_pose(m.data(), m.size(), &c), VRP_OK);
  EXPECT_EQ(c.sequence, 3u);
  EXPECT_EQ(c.tracking_state, VRP_TRACKING_TRACKING);
}

TEST(MessageAbi, AnInvalidMessageIsADecodeErrorNamingTheRule) {
  const auto m = vector_bytes("invalid_bad_magic");
  vrp_message_info info{};
  info.size = sizeof info;
  EXPECT_EQ(vrp_message_parse(m.data(), m.size(), &info), VRP_ERROR_DECODE);
  EXPECT_NE(std::strstr(vrp_last_error(), "bad_magic"), nullptr) << vrp_last_error();
  EXPECT_EQ(vrp_message_parse(nullptr, 0, &info), VRP_ERROR_DECODE);
  EXPECT_EQ(vrp_message_parse(m.data(), m.size(), nullptr), VRP_ERROR_INVALID_ARGUMENT);
}

}  // namespace
