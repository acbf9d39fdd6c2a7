// Encoding: what the C++ publisher writes is byte-identical to the golden vectors, and an encoder
// refuses any input a decoder would reject.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <vector>

#include "protocol/codec.hpp"

namespace fs = std::filesystem;
using namespace vrp::protocol;

namespace {

std::vector<uint8_t> read_vector(const std::string& name) {
  std::ifstream f(fs::path(VRP_TEST_VECTORS_DIR) / (name + ".bin"), std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

RecordInput input_of(const RecordView& r, std::vector<float>& weights) {
  weights.clear();
  for (size_t i = 0; i < r.weight_count; ++i) weights.push_back(r.weight(i));
  RecordInput in;
  static_cast<StateFields&>(in) = r;  // sequence, timestamps, pose, confidence, tracking state
  in.frame = r.frame;
  in.prop_id = r.prop_id;
  in.weights = weights.data();
  in.weight_count = weights.size();
  return in;
}

TEST(ProtocolEncode, ReEncodingSinglePropVectorsGivesTheSameBytes) {
  for (const char* name : {"prop_state_rigid", "prop_state_two_weights_camera_frame", "prop_state_lost",
                           "prop_state_many_weights", "prop_state_predicted"}) {
    const auto blob = read_vector(name);
    auto view = std::make_unique<MessageView>();
    ASSERT_TRUE(view->parse(blob.data(), blob.size())) << name;
    std::vector<float> w;
    const RecordInput in = input_of(view->record(0), w);
    std::vector<uint8_t> out(prop_state_size(in));
    DecodeStatus st;
    ASSERT_EQ(encode_prop_state(in, out.data(), out.size(), &st), blob.size()) << name << ": " << st.detail;
    EXPECT_EQ(out, blob) << name;
  }
}

TEST(ProtocolEncode, ReEncodingABundleGivesTheSameBytes) {
  const auto blob = read_vector("frame_bundle_three");
  auto view = std::make_unique<MessageView>();
  ASSERT_TRUE(view->parse(blob.data(), blob.size()));
  std::vector<std::vector<float>> w(view->record_count());
  std::vector<RecordInput> in;
  for (size_t i = 0; i < view->record_count(); ++i) in.push_back(input_of(view->record(i), w[i]));
  std::vector<uint8_t> out(frame_bundle_size(in.data(), in.size()));
  ASSERT_EQ(encode_frame_bundle(in.data(), in.size(), out.data(), out.size(), nullptr), blob.size());
  EXPECT_EQ(out, blob);
}

TEST(ProtocolEncode, ReEncodingACameraPoseGivesTheSameBytes) {
  const auto blob = read_vector("camera_pose");
  auto view = std::make_unique<MessageView>();
  ASSERT_TRUE(view->parse(blob.data(), blob.size()));
  std::vector<uint8_t> out(blob.size());
  ASSERT_EQ(encode_camera_pose(view->camera_pose(), out.data(), out.size(), nullptr), blob.size());
  EXPECT_EQ(out, blob);
}

TEST(ProtocolEncode, RefusesWhatADecoderWouldReject) {
  std::vector<uint8_t> out(4096);
  RecordInput in;
  in.prop_id = "cup";
  in.pose.orientation = {0, 0, 0, 0.5f};
  DecodeStatus st;
  EXPECT_EQ(encode_prop_state(in, out.data(), out.size(), &st), 0u);
  EXPECT_EQ(st.error, DecodeError::not_unit_quaternion);

  in.pose.orientation = {0, 0, 0, 1};
  in.prop_id = "a/b";
  EXPECT_EQ(encode_prop_state(in, out.data(), out.size(), &st), 0u);
  EXPECT_EQ(st.error, DecodeError::invalid_prop_id);

  in.prop_id = "";
  EXPECT_EQ(encode_prop_state(in, out.data(), out.size(), &st), 0u);
  EXPECT_EQ(st.error, DecodeError::invalid_prop_id);

  in.prop_id = "cup";
  const float w[2] = {0.5f, 1.5f};
  in.weights = w;
  in.weight_count = 2;
  EXPECT_EQ(encode_prop_state(in, out.data(), out.size(), &st), 0u);
  EXPECT_EQ(st.error, DecodeError::out_of_range);
}

TEST(ProtocolEncode, TooSmallABufferWritesNothing) {
  RecordInput in;
  in.prop_id = "cup";
  std::vector<uint8_t> out(prop_state_size(in) - 1, 0xEE);
  DecodeStatus st;
  EXPECT_EQ(encode_prop_state(in, out.data(), out.size(), &st), 0u);
  EXPECT_TRUE(st);
  for (uint8_t b : out) ASSERT_EQ(b, 0xEE);
}

}  // namespace
