#include "protocol/abi_convert.hpp"

#include <cstring>
#include <string>

#include "core/abi_checks.hpp"

namespace vrp::protocol {
namespace {

std::string_view prop_id_of(const vrp_prop_state& s, const char* where) {
  const void* nul = std::memchr(s.prop_id, '\0', sizeof s.prop_id);
  if (nul == nullptr) throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(where) + ".prop_id is not NUL-terminated");
  return std::string_view(s.prop_id, static_cast<size_t>(static_cast<const char*>(nul) - s.prop_id));
}

// vrp_prop_state and vrp_camera_pose name these fields alike.
template <typename AbiState>
void read_state(const AbiState& in, StateFields* out) {
  out->capture_time_ns = in.capture_time_ns;
  for (size_t i = 0; i < 3; ++i) out->pose.position[i] = in.position[i];
  for (size_t i = 0; i < 4; ++i) out->pose.orientation[i] = in.orientation[i];
  out->confidence = in.confidence;
  out->tracking_state = static_cast<TrackingState>(in.tracking_state);
}

template <typename AbiState>
void write_state(const StateFields& in, AbiState* out) {
  out->tracking_state = static_cast<int32_t>(in.tracking_state);
  out->sequence = in.sequence;
  out->capture_time_ns = in.capture_time_ns;
  out->publish_time_ns = in.publish_time_ns;
  for (size_t i = 0; i < 3; ++i) out->position[i] = in.pose.position[i];
  for (size_t i = 0; i < 4; ++i) out->orientation[i] = in.pose.orientation[i];
  out->confidence = in.confidence;
}

}  // namespace

RecordInput record_input(const vrp_prop_state& s, const char* where) {
  require_size(s.size, sizeof(vrp_prop_state), "vrp_prop_state");
  if (s.frame < 0 || s.frame > 1) throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(where) + ".frame is not a vrp_frame");
  if (s.tracking_state < 0 || s.tracking_state > 2)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(where) + ".tracking_state is not a vrp_tracking_state");
  if (s.weight_count > kMaxWeights)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(where) + ".weight_count is over VRP_MAX_WEIGHTS");
  if (s.weight_count > 0 && s.weights == nullptr)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(where) + ".weights is NULL");
  RecordInput in;
  read_state(s, &in);
  in.frame = static_cast<Frame>(s.frame);
  in.prop_id = prop_id_of(s, where);
  in.weights = s.weights;
  in.weight_count = s.weight_count;
  return in;
}

void write_prop_state(const RecordView& r, vrp_prop_state* out) {
  require_size(out->size, sizeof(vrp_prop_state), "vrp_prop_state");
  out->weight_count = r.weight_count;
  if (r.weight_count > out->weight_capacity || (r.weight_count > 0 && out->weights == nullptr))
    throw Error(VRP_ERROR_BUFFER_TOO_SMALL, "the message has " + std::to_string(r.weight_count) +
                                                " weights, the buffer holds " + std::to_string(out->weight_capacity));
  std::memcpy(out->prop_id, r.prop_id.data(), r.prop_id.size());
  out->prop_id[r.prop_id.size()] = '\0';
  out->frame = static_cast<int32_t>(r.frame);
  write_state(r, out);
  for (size_t i = 0; i < r.weight_count; ++i) out->weights[i] = r.weight(i);
}

void write_camera_pose(const CameraPoseValue& c, vrp_camera_pose* out) {
  require_size(out->size, sizeof(vrp_camera_pose), "vrp_camera_pose");
  write_state(c, out);
}

CameraPoseValue camera_pose_input(const vrp_camera_pose& c) {
  require_size(c.size, sizeof(vrp_camera_pose), "vrp_camera_pose");
  if (c.tracking_state < 0 || c.tracking_state > 2)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "pose.tracking_state is not a vrp_tracking_state");
  CameraPoseValue v;
  read_state(c, &v);
  return v;
}

}  // namespace vrp::protocol
