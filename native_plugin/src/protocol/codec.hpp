// Protocol v1 codec (spec: protocol/README.md). Decoding is zero-copy and allocation-free: a
// MessageView validates the whole message once, then hands out views into the caller's buffer.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace vrp::protocol {

inline constexpr uint8_t kMagic[4] = {'V', 'R', 'P', 'M'};
inline constexpr uint8_t kVersionMajor = 1;
inline constexpr uint8_t kVersionMinor = 0;
inline constexpr size_t kHeaderSize = 12;
inline constexpr size_t kRecordFixedSize = 64;
inline constexpr size_t kCameraPoseSize = 60;
inline constexpr size_t kMaxWeights = 1024;
inline constexpr size_t kMaxBundleRecords = 256;
inline constexpr size_t kMaxPropId = 64;
inline constexpr double kQuaternionTolerance = 1e-3;

enum class MessageType : uint16_t { prop_state = 1, frame_bundle = 2, camera_pose = 3 };
enum class Frame : uint8_t { camera = 0, world = 1 };
enum class TrackingState : uint8_t { lost = 0, tracking = 1, predicted = 2 };

// One value per rule of protocol/README.md §5, in the same words.
enum class DecodeError : uint8_t {
  none = 0,
  truncated,
  length_mismatch,
  bad_magic,
  unsupported_version,
  unknown_message_type,
  invalid_enum,
  invalid_prop_id,
  too_many,
  weights_out_of_bounds,
  non_finite,
  not_unit_quaternion,
  out_of_range,
};
const char* error_name(DecodeError e) noexcept;

struct Pose {
  std::array<float, 3> position{0, 0, 0};
  std::array<float, 4> orientation{0, 0, 0, 1};  // x y z w
};

// What every state starts with: a PropState record and a CameraPose share their first 56 bytes.
struct StateFields {
  uint64_t sequence = 0;
  uint64_t capture_time_ns = 0;
  uint64_t publish_time_ns = 0;
  Pose pose;
  float confidence = 0;
  TrackingState tracking_state = TrackingState::lost;
};

// A validated PropState record inside a caller's buffer. Valid while that buffer lives.
struct RecordView : StateFields {
  Frame frame = Frame::camera;
  std::string_view prop_id;
  uint16_t weight_count = 0;
  const uint8_t* weights_le = nullptr;  // weight_count little-endian f32s

  float weight(size_t i) const noexcept;
};

struct CameraPoseValue : StateFields {};

struct DecodeStatus {
  DecodeError error = DecodeError::none;
  std::string detail;  // "<rule>: <where and what>", empty when ok
  explicit operator bool() const noexcept { return error == DecodeError::none; }
};

class MessageView {
 public:
  // Validates the whole message. On failure the view is empty and the status names the rule.
  DecodeStatus parse(const uint8_t* data, size_t size);

  MessageType type() const noexcept { return type_; }
  uint8_t version_minor() const noexcept { return minor_; }
  size_t record_count() const noexcept { return count_; }
  const RecordView& record(size_t i) const noexcept { return records_[i]; }
  const CameraPoseValue& camera_pose() const noexcept { return camera_; }

 private:
  MessageType type_ = MessageType::prop_state;
  uint8_t minor_ = 0;
  size_t count_ = 0;
  std::array<RecordView, kMaxBundleRecords> records_{};
  CameraPoseValue camera_{};
};

// What a publisher fills in to encode one record.
struct RecordInput : StateFields {
  Frame frame = Frame::camera;
  std::string_view prop_id;
  const float* weights = nullptr;
  size_t weight_count = 0;
};

size_t record_size(const RecordInput& r) noexcept;
size_t prop_state_size(const RecordInput& r) noexcept;
size_t frame_bundle_size(const RecordInput* records, size_t count) noexcept;

// Encoders write into `out` (capacity `cap`) and return the bytes written. They validate the input
// by the decoder's rules first: on a violation they write nothing and return 0 with `status` set;
// a too-small buffer also returns 0 (with status.error == none), check the *_size functions.
size_t encode_prop_state(const RecordInput& r, uint8_t* out, size_t cap, DecodeStatus* status);
size_t encode_frame_bundle(const RecordInput* records, size_t count, uint8_t* out, size_t cap, DecodeStatus* status);
size_t encode_camera_pose(const CameraPoseValue& c, uint8_t* out, size_t cap, DecodeStatus* status);

}  // namespace vrp::protocol
