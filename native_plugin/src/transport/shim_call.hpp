// Turns a failing zenoh shim status into a vrp::Error carrying the shim's own message.
#pragma once

#include <string>

#include "core/errors.hpp"
#include "transport/zenoh_shim.h"

namespace vrp::transport {

inline void check_shim(int32_t status) {
  if (status != VRP_OK) throw Error(static_cast<vrp_status>(status), vrpz_last_error());
}

}  // namespace vrp::transport
