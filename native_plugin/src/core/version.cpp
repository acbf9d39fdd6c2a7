#include <string>

#include "errors.hpp"
#include "inference/onnxruntime_info.hpp"
#include "transport/zenoh_shim.h"
#include "vrprop.h"

#ifndef VRP_VERSION_STRING
#error "VRP_VERSION_STRING must be defined by the build (from the top-level VERSION file)"
#endif

namespace {
std::string api_version_text(uint32_t v) {
  return std::to_string(VRP_VERSION_MAJOR(v)) + "." + std::to_string(VRP_VERSION_MINOR(v)) + "." +
         std::to_string(VRP_VERSION_PATCH(v));
}
}  // namespace

extern "C" uint32_t vrp_api_version(void) { return VRP_API_VERSION; }

extern "C" const char* vrp_version_string(void) { return VRP_VERSION_STRING; }

extern "C" const char* vrp_build_info(void) {
  // Built once (thread-safe static initialisation); the dependencies' versions never change.
  static const std::string info = [] {
    const char* zenoh = vrpz_zenoh_version();
    return std::string("vrprop ") + VRP_VERSION_STRING + " (api " + api_version_text(VRP_API_VERSION) +
           "; onnxruntime " + vrp::onnxruntime_version() + "; zenoh " + (zenoh ? zenoh : "?") + ")";
  }();
  return info.c_str();
}

extern "C" int32_t vrp_check_api_version(uint32_t caller) {
  return vrp::guard("vrp_check_api_version", [&] {
    const uint32_t ours = VRP_API_VERSION;
    if (VRP_VERSION_MAJOR(caller) != VRP_VERSION_MAJOR(ours) || VRP_VERSION_MINOR(caller) > VRP_VERSION_MINOR(ours)) {
      throw vrp::Error(VRP_ERROR_VERSION_MISMATCH, "caller was built for vrprop API " + api_version_text(caller) +
                                                       " but this library implements " + api_version_text(ours));
    }
  });
}
