// Conversions between the C ABI structs of vrprop.h and the codec's types, with the checks the
// C side needs (NUL-terminated ids, buffer capacities, enum ranges).
#pragma once

#include "protocol/codec.hpp"
#include "vrprop.h"

namespace vrp::protocol {

// Reads a caller's state for publishing. Throws vrp::Error (INVALID_ARGUMENT) naming the field.
RecordInput record_input(const vrp_prop_state& s, const char* where);

// Writes a decoded record into a caller's struct (weights into its buffer; two-call idiom).
void write_prop_state(const RecordView& r, vrp_prop_state* out);
void write_camera_pose(const CameraPoseValue& c, vrp_camera_pose* out);
CameraPoseValue camera_pose_input(const vrp_camera_pose& c);

}  // namespace vrp::protocol
