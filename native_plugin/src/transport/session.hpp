// The object behind the opaque vrp_session handle.
#pragma once

#include "transport/zenoh_shim.h"
#include "vrprop.h"

struct vrp_session {
  VrpzSession* zenoh;
};
