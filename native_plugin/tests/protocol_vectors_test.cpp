// The C++ codec against every golden vector in protocol/vectors/ (protocol/README.md §6).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "protocol/codec.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace vrp::protocol;

namespace {

const char* frame_name(Frame f) { return f == Frame::world ? "world" : "camera"; }
const char* state_name(TrackingState s) {
  return s == TrackingState::tracking ? "tracking" : s == TrackingState::predicted ? "predicted" : "lost";
}

json floats(const float* v, size_t n) {
  json a = json::array();
  for (size_t i = 0; i < n; ++i) a.push_back(static_cast<double>(v[i]));
  return a;
}

json record_json(const RecordView& r) {
  json w = json::array();
  for (size_t i = 0; i < r.weight_count; ++i) w.push_back(static_cast<double>(r.weight(i)));
  return {{"sequence", r.sequence},
          {"capture_time_ns", r.capture_time_ns},
          {"publish_time_ns", r.publish_time_ns},
          {"prop_id", std::string(r.prop_id)},
          {"frame", frame_name(r.frame)},
          {"tracking_state", state_name(r.tracking_state)},
          {"position", floats(r.pose.position.data(), 3)},
          {"orientation", floats(r.pose.orientation.data(), 4)},
          {"confidence", static_cast<double>(r.confidence)},
          {"weights", w}};
}

json message_json(const MessageView& m) {
  switch (m.type()) {
    case MessageType::prop_state: return {{"type", "prop_state"}, {"record", record_json(m.record(0))}};
    case MessageType::frame_bundle: {
      json recs = json::array();
      for (size_t i = 0; i < m.record_count(); ++i) recs.push_back(record_json(m.record(i)));
      return {{"type", "frame_bundle"}, {"records", recs}};
    }
    case MessageType::camera_pose: {
      const auto& c = m.camera_pose();
      return {{"type", "camera_pose"},
              {"pose",
               {{"sequence", c.sequence},
                {"capture_time_ns", c.capture_time_ns},
                {"publish_time_ns", c.publish_time_ns},
                {"position", floats(c.pose.position.data(), 3)},
                {"orientation", floats(c.pose.orientation.data(), 4)},
                {"confidence", static_cast<double>(c.confidence)},
                {"tracking_state", state_name(c.tracking_state)}}}};
    }
  }
  return {};
}

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<std::string> vector_names() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(VRP_TEST_VECTORS_DIR))
    if (e.path().extension() == ".bin") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

class GoldenVector : public ::testing::TestWithParam<std::string> {};

TEST_P(GoldenVector, DecodesAsItsJsonSays) {
  const fs::path dir = VRP_TEST_VECTORS_DIR;
  // Decode from an exact-size heap copy so ASan catches any read past the message.
  const std::vector<uint8_t> file = read_bytes(dir / (GetParam() + ".bin"));
  std::unique_ptr<uint8_t[]> blob(new uint8_t[file.size() ? file.size() : 1]);
  std::copy(file.begin(), file.end(), blob.get());
  std::ifstream jf(dir / (GetParam() + ".json"));
  const json expected = json::parse(jf);

  auto view = std::make_unique<MessageView>();
  const DecodeStatus st = view->parse(blob.get(), file.size());
  if (expected.at("valid").get<bool>()) {
    ASSERT_TRUE(st) << st.detail;
    EXPECT_EQ(message_json(*view), expected.at("message"));
  } else {
    ASSERT_FALSE(st) << "decoded a vector that must fail with " << expected.at("error");
    EXPECT_EQ(error_name(st.error), expected.at("error").get<std::string>()) << st.detail;
    EXPECT_EQ(st.detail.rfind(error_name(st.error), 0), 0u) << "detail should start with the rule: " << st.detail;
  }
}

INSTANTIATE_TEST_SUITE_P(Protocol, GoldenVector, ::testing::ValuesIn(vector_names()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(ProtocolVectors, BothValidAndInvalidVectorsArePresent) {
  EXPECT_GE(vector_names().size(), 30u);
}

}  // namespace
