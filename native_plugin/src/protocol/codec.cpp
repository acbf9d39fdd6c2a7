#include "codec.hpp"

#include <cmath>
#include <cstring>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the codec loads little-endian fields with memcpy; add byte swapping for big-endian hosts"
#endif

namespace vrp::protocol {
namespace {

template <typename T>
T load(const uint8_t* p) noexcept {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <typename T>
uint8_t* store(uint8_t* p, T v) noexcept {
  std::memcpy(p, &v, sizeof v);
  return p + sizeof v;
}

DecodeStatus fail(DecodeError e, const std::string& where, const std::string& what) {
  return {e, std::string(error_name(e)) + ": " + where + ": " + what};
}

bool prop_id_char_ok(char c) noexcept {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

// Bytes 0-55 of a record or camera pose: sequence, timestamps, position, orientation, confidence.
void load_state(const uint8_t* p, TrackingState state, StateFields* out) noexcept {
  out->sequence = load<uint64_t>(p);
  out->capture_time_ns = load<uint64_t>(p + 8);
  out->publish_time_ns = load<uint64_t>(p + 16);
  for (size_t i = 0; i < 3; ++i) out->pose.position[i] = load<float>(p + 24 + 4 * i);
  for (size_t i = 0; i < 4; ++i) out->pose.orientation[i] = load<float>(p + 36 + 4 * i);
  out->confidence = load<float>(p + 52);
  out->tracking_state = state;
}

// Finite values, unit quaternion, confidence and weights in 0-1: the last checks of §5, in order.
DecodeStatus check_values(const std::string& where, const Pose& pose, float confidence, const uint8_t* weights_le,
                          size_t weight_count) {
  bool finite = std::isfinite(confidence);
  for (float v : pose.position) finite = finite && std::isfinite(v);
  for (float v : pose.orientation) finite = finite && std::isfinite(v);
  for (size_t i = 0; i < weight_count; ++i) finite = finite && std::isfinite(load<float>(weights_le + 4 * i));
  if (!finite) return fail(DecodeError::non_finite, where, "NaN or infinity in position, orientation, confidence or weights");
  // Norm in double, as every codec computes it, so all agree at the tolerance's edge.
  double n2 = 0;
  for (float q : pose.orientation) n2 += static_cast<double>(q) * static_cast<double>(q);
  const double norm = std::sqrt(n2);
  if (std::fabs(norm - 1.0) > kQuaternionTolerance)
    return fail(DecodeError::not_unit_quaternion, where, "orientation has norm " + std::to_string(norm) + ", not 1");
  if (!(confidence >= 0.0f && confidence <= 1.0f))
    return fail(DecodeError::out_of_range, where, "confidence " + std::to_string(confidence) + " outside 0-1");
  for (size_t i = 0; i < weight_count; ++i) {
    const float w = load<float>(weights_le + 4 * i);
    if (!(w >= 0.0f && w <= 1.0f))
      return fail(DecodeError::out_of_range, where, "weight " + std::to_string(i) + " = " + std::to_string(w) + " outside 0-1");
  }
  return {};
}

DecodeStatus parse_record(const uint8_t* p, size_t len, const std::string& where, RecordView* out) {
  if (len < kRecordFixedSize)
    return fail(DecodeError::truncated, where, std::to_string(len) + " bytes, fixed part needs 64");
  const uint8_t frame = p[56], state = p[57], id_len = p[58];
  const uint16_t weight_count = load<uint16_t>(p + 60);
  if (frame > 1) return fail(DecodeError::invalid_enum, where, "frame value " + std::to_string(frame) + " is not defined");
  if (state > 2) return fail(DecodeError::invalid_enum, where, "tracking_state value " + std::to_string(state) + " is not defined");
  if (id_len < 1 || id_len > kMaxPropId)
    return fail(DecodeError::invalid_prop_id, where, "prop_id_length " + std::to_string(id_len) + " outside 1-64");
  if (weight_count > kMaxWeights)
    return fail(DecodeError::too_many, where, "weight_count " + std::to_string(weight_count) + " over 1024");
  const size_t id_end = kRecordFixedSize + id_len;
  if (id_end > len) return fail(DecodeError::truncated, where, "prop_id runs past the record");
  const char* id = reinterpret_cast<const char*>(p + kRecordFixedSize);
  for (size_t i = 0; i < id_len; ++i)
    if (!prop_id_char_ok(id[i])) return fail(DecodeError::invalid_prop_id, where, "prop_id has characters outside [A-Za-z0-9_-]");
  const size_t weights_end = id_end + 4u * weight_count;
  if (weights_end > len)
    return fail(DecodeError::weights_out_of_bounds, where,
                std::to_string(weight_count) + " weights need " + std::to_string(weights_end) + " bytes, record has " +
                    std::to_string(len));
  RecordView r;
  load_state(p, static_cast<TrackingState>(state), &r);
  r.frame = static_cast<Frame>(frame);
  r.prop_id = std::string_view(id, id_len);
  r.weight_count = weight_count;
  r.weights_le = p + id_end;
  DecodeStatus st = check_values(where, r.pose, r.confidence, r.weights_le, weight_count);
  if (st) *out = r;
  return st;
}

}  // namespace

const char* error_name(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::none: return "none";
    case DecodeError::truncated: return "truncated";
    case DecodeError::length_mismatch: return "length_mismatch";
    case DecodeError::bad_magic: return "bad_magic";
    case DecodeError::unsupported_version: return "unsupported_version";
    case DecodeError::unknown_message_type: return "unknown_message_type";
    case DecodeError::invalid_enum: return "invalid_enum";
    case DecodeError::invalid_prop_id: return "invalid_prop_id";
    case DecodeError::too_many: return "too_many";
    case DecodeError::weights_out_of_bounds: return "weights_out_of_bounds";
    case DecodeError::non_finite: return "non_finite";
    case DecodeError::not_unit_quaternion: return "not_unit_quaternion";
    case DecodeError::out_of_range: return "out_of_range";
  }
  return "unknown";
}

float RecordView::weight(size_t i) const noexcept { return i < weight_count ? load<float>(weights_le + 4 * i) : 0.0f; }

DecodeStatus MessageView::parse(const uint8_t* data, size_t size) {
  count_ = 0;
  const std::string msg = "message";
  if (data == nullptr && size != 0) return fail(DecodeError::truncated, msg, "NULL data");
  if (size < kHeaderSize) return fail(DecodeError::truncated, msg, std::to_string(size) + " bytes, the header needs 12");
  if (std::memcmp(data, kMagic, 4) != 0) return fail(DecodeError::bad_magic, msg, "first four bytes are not VRPM");
  if (data[4] != kVersionMajor)
    return fail(DecodeError::unsupported_version, msg, "protocol version " + std::to_string(data[4]) + ".x, this reader supports 1.x");
  const uint16_t type = load<uint16_t>(data + 6);
  if (type < 1 || type > 3) return fail(DecodeError::unknown_message_type, msg, "message type " + std::to_string(type));
  const uint64_t end = kHeaderSize + static_cast<uint64_t>(load<uint32_t>(data + 8));
  if (size < end) return fail(DecodeError::truncated, msg, std::to_string(size) + " bytes, header announces " + std::to_string(end));
  if (size > end)
    return fail(DecodeError::length_mismatch, msg, std::to_string(size) + " bytes, header announces " + std::to_string(end));

  const uint8_t* body = data + kHeaderSize;
  const size_t body_len = size - kHeaderSize;
  const auto mtype = static_cast<MessageType>(type);
  DecodeStatus st;
  size_t count = 0;
  if (mtype == MessageType::prop_state) {
    st = parse_record(body, body_len, "record", &records_[0]);
    count = 1;
  } else if (mtype == MessageType::frame_bundle) {
    if (body_len < 4) return fail(DecodeError::truncated, msg, "frame bundle body shorter than 4 bytes");
    count = load<uint16_t>(body);
    if (count > kMaxBundleRecords) return fail(DecodeError::too_many, msg, "frame bundle count " + std::to_string(count) + " over 256");
    size_t off = 4;
    for (size_t i = 0; i < count && st; ++i) {
      const std::string where = "record " + std::to_string(i);
      if (body_len - off < 4) return fail(DecodeError::truncated, where, "no room for its length");
      const uint32_t rec_len = load<uint32_t>(body + off);
      off += 4;
      if (rec_len > body_len - off) return fail(DecodeError::truncated, where, "length " + std::to_string(rec_len) + " runs past the body");
      st = parse_record(body + off, rec_len, where, &records_[i]);
      off += rec_len;
    }
  } else {
    if (body_len < kCameraPoseSize) return fail(DecodeError::truncated, "camera pose", "body shorter than 60 bytes");
    const uint8_t state = body[56];
    if (state > 2) return fail(DecodeError::invalid_enum, "camera pose", "tracking_state value " + std::to_string(state) + " is not defined");
    CameraPoseValue c;
    load_state(body, static_cast<TrackingState>(state), &c);
    st = check_values("camera pose", c.pose, c.confidence, nullptr, 0);
    if (st) camera_ = c;
  }
  if (!st) return st;
  type_ = mtype;
  minor_ = data[5];
  count_ = count;
  return st;
}

size_t record_size(const RecordInput& r) noexcept { return kRecordFixedSize + r.prop_id.size() + 4 * r.weight_count; }
size_t prop_state_size(const RecordInput& r) noexcept { return kHeaderSize + record_size(r); }
size_t frame_bundle_size(const RecordInput* records, size_t count) noexcept {
  size_t n = kHeaderSize + 4;
  for (size_t i = 0; i < count; ++i) n += 4 + record_size(records[i]);
  return n;
}

namespace {

uint8_t* write_header(uint8_t* p, MessageType type, size_t body_len) noexcept {
  std::memcpy(p, kMagic, 4);
  p[4] = kVersionMajor;
  p[5] = kVersionMinor;
  p = store<uint16_t>(p + 6, static_cast<uint16_t>(type));
  return store<uint32_t>(p, static_cast<uint32_t>(body_len));
}

// Writes bytes 0-55 (see load_state) and returns the next byte.
uint8_t* write_state(uint8_t* p, const StateFields& s) noexcept {
  p = store(p, s.sequence);
  p = store(p, s.capture_time_ns);
  p = store(p, s.publish_time_ns);
  for (float v : s.pose.position) p = store(p, v);
  for (float v : s.pose.orientation) p = store(p, v);
  return store(p, s.confidence);
}

// The checks that must pass before a record's size is even meaningful.
DecodeStatus check_input(const RecordInput& r) {
  if (r.prop_id.empty() || r.prop_id.size() > kMaxPropId)
    return fail(DecodeError::invalid_prop_id, "record", "prop_id must have 1-64 characters");
  if (r.weight_count > kMaxWeights) return fail(DecodeError::too_many, "record", "more than 1024 weights");
  if (r.weight_count > 0 && r.weights == nullptr) return fail(DecodeError::weights_out_of_bounds, "record", "NULL weights");
  return {};
}

// Writes one record and re-parses it, so an encoder can never emit what a decoder rejects.
DecodeStatus write_record(const RecordInput& r, uint8_t* p) {
  uint8_t* q = write_state(p, r);
  *q++ = static_cast<uint8_t>(r.frame);
  *q++ = static_cast<uint8_t>(r.tracking_state);
  *q++ = static_cast<uint8_t>(r.prop_id.size());
  *q++ = 0;
  q = store<uint16_t>(q, static_cast<uint16_t>(r.weight_count));
  q = store<uint16_t>(q, 0);
  std::memcpy(q, r.prop_id.data(), r.prop_id.size());
  q += r.prop_id.size();
  if (r.weight_count) std::memcpy(q, r.weights, 4 * r.weight_count);
  RecordView check;
  return parse_record(p, record_size(r), "record", &check);
}

}  // namespace

size_t encode_prop_state(const RecordInput& r, uint8_t* out, size_t cap, DecodeStatus* status) {
  DecodeStatus local;
  DecodeStatus& st = status ? *status : local;
  st = check_input(r);
  const size_t n = prop_state_size(r);
  if (!st || out == nullptr || cap < n) return 0;
  st = write_record(r, write_header(out, MessageType::prop_state, n - kHeaderSize));
  return st ? n : 0;
}

size_t encode_frame_bundle(const RecordInput* records, size_t count, uint8_t* out, size_t cap, DecodeStatus* status) {
  DecodeStatus local;
  DecodeStatus& st = status ? *status : local;
  st = {};
  if (count > kMaxBundleRecords) {
    st = fail(DecodeError::too_many, "frame bundle", "more than 256 records");
    return 0;
  }
  if (count > 0 && records == nullptr) return 0;
  for (size_t i = 0; i < count; ++i)
    if (!(st = check_input(records[i]))) return 0;
  const size_t n = frame_bundle_size(records, count);
  if (out == nullptr || cap < n) return 0;
  uint8_t* p = write_header(out, MessageType::frame_bundle, n - kHeaderSize);
  p = store<uint16_t>(p, static_cast<uint16_t>(count));
  p = store<uint16_t>(p, 0);
  for (size_t i = 0; i < count; ++i) {
    const size_t len = record_size(records[i]);
    p = store<uint32_t>(p, static_cast<uint32_t>(len));
    st = write_record(records[i], p);
    if (!st) return 0;
    p += len;
  }
  return n;
}

size_t encode_camera_pose(const CameraPoseValue& c, uint8_t* out, size_t cap, DecodeStatus* status) {
  DecodeStatus local;
  DecodeStatus& st = status ? *status : local;
  st = check_values("camera pose", c.pose, c.confidence, nullptr, 0);
  const size_t n = kHeaderSize + kCameraPoseSize;
  if (!st || out == nullptr || cap < n) return 0;
  uint8_t* p = write_state(write_header(out, MessageType::camera_pose, kCameraPoseSize), c);
  *p++ = static_cast<uint8_t>(c.tracking_state);
  std::memset(p, 0, 3);
  return n;
}

}  // namespace vrp::protocol
