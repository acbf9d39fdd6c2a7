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
  in.capture_time_ns = s.capture_time_ns;
  for (size_t i = 0; i < 3; ++i) in.pose.position[i] = s.position[i];
  for (size_t i = 0; i < 4; ++i) in.pose.orientation[i] = s.orientation[i];
  in.confidence = s.confidence;
  in.frame = static_cast<Frame>(s.frame);
  in.tracking_state = static_cast<TrackingState>(s.tracking_state);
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
  out->tracking_state = static_cast<int32_t>(r.tracking_state);
  out->sequence = r.sequence;
  out->capture_time_ns = r.capture_time_ns;
  out->publish_time_ns = r.publish_time_ns;
  for (size_t i = 0; i < 3; ++i) out->position[i] = r.pose.position[i];
  for (size_t i = 0; i < 4; ++i) out->orientation[i] = r.pose.orientation[i];
  out->confidence = r.confidence;
  for (size_t i = 0; i < r.weight_count; ++i) out->weights[i] = r.weight(i);
}

void write_camera_pose(const CameraPoseValue& c, vrp_camera_pose* out) {
  require_size(out->size, sizeof(vrp_camera_pose), "vrp_camera_pose");
  out->tracking_state = static_cast<int32_t>(c.tracking_state);
  out->sequence = c.sequence;
  out->capture_time_ns = c.capture_time_ns;
  out->publish_time_ns = c.publish_time_ns;
  for (size_t i = 0; i < 3; ++i) out->position[i] = c.pose.position[i];
  for (size_t i = 0; i < 4; ++i) out->orientation[i] = c.pose.orientation[i];
  out->confidence = c.confidence;
}

CameraPoseValue camera_pose_input(const vrp_camera_pose& c) {
  require_size(c.size, sizeof(vrp_camera_pose), "vrp_camera_pose");
  if (c.tracking_state < 0 || c.tracking_state > 2)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "pose.tracking_state is not a vrp_tracking_state");
  CameraPoseValue v;
  v.capture_time_ns = c.capture_time_ns;
  for (size_t i = 0; i < 3; ++i) v.pose.position[i] = c.position[i];
  for (size_t i = 0; i < 4; ++i) v.pose.orientation[i] = c.orientation[i];
  v.confidence = c.confidence;
  v.tracking_state = static_cast<TrackingState>(c.tracking_state);
  return v;
}

}  // namespace vrp::protocol
