// vrp_message_*: the codec for C clients. Each call validates the whole message first.
#include <memory>

#include "core/abi_checks.hpp"
#include "protocol/abi_convert.hpp"

namespace {

// One view per thread: a MessageView holds 256 record slots, too big for a caller's stack frame
// and not worth an allocation per message.
const vrp::protocol::MessageView& parse_or_throw(const uint8_t* data, size_t size) {
  thread_local auto view = std::make_unique<vrp::protocol::MessageView>();
  const vrp::protocol::DecodeStatus st = view->parse(data, size);
  if (!st) throw vrp::Error(VRP_ERROR_DECODE, st.detail);
  return *view;
}

}  // namespace

extern "C" int32_t vrp_message_parse(const uint8_t* data, size_t size, vrp_message_info* info) {
  return vrp::guard("vrp_message_parse", [&] {
    vrp::require(info, "info");
    vrp::require_size(info->size, sizeof(vrp_message_info), "vrp_message_info");
    const auto& m = parse_or_throw(data, size);
    info->type = static_cast<int32_t>(m.type());
    info->version_minor = m.version_minor();
    info->record_count = static_cast<uint32_t>(m.record_count());
  });
}

extern "C" int32_t vrp_message_prop_state(const uint8_t* data, size_t size, uint32_t index, vrp_prop_state* out) {
  return vrp::guard("vrp_message_prop_state", [&] {
    vrp::require(out, "out");
    const auto& m = parse_or_throw(data, size);
    if (index >= m.record_count())
      throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "record " + std::to_string(index) + " requested, the message has " +
                                                       std::to_string(m.record_count()));
    vrp::protocol::write_prop_state(m.record(index), out);
  });
}

extern "C" int32_t vrp_message_camera_pose(const uint8_t* data, size_t size, vrp_camera_pose* out) {
  return vrp::guard("vrp_message_camera_pose", [&] {
    vrp::require(out, "out");
    const auto& m = parse_or_throw(data, size);
    if (m.type() != vrp::protocol::MessageType::camera_pose)
      throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "the message is not a CameraPose");
    vrp::protocol::write_camera_pose(m.camera_pose(), out);
  });
}
