#include "errors.hpp"

namespace vrp {
namespace {
thread_local std::string t_last_error;
}

void set_last_error(const std::string& message) noexcept {
  try {
    t_last_error = message;
  } catch (...) {
    t_last_error.clear();  // out of memory while reporting: an empty message beats a crash
  }
}

void clear_last_error() noexcept { t_last_error.clear(); }

int32_t fail(vrp_status status, const std::string& message) noexcept {
  set_last_error(message);
  return status;
}

}  // namespace vrp

extern "C" const char* vrp_last_error(void) { return vrp::t_last_error.c_str(); }

extern "C" const char* vrp_status_string(int32_t status) {
  switch (status) {
    case VRP_OK: return "VRP_OK";
    case VRP_NO_SAMPLE: return "VRP_NO_SAMPLE";
    case VRP_ERROR_INVALID_ARGUMENT: return "VRP_ERROR_INVALID_ARGUMENT";
    case VRP_ERROR_VERSION_MISMATCH: return "VRP_ERROR_VERSION_MISMATCH";
    case VRP_ERROR_OUT_OF_MEMORY: return "VRP_ERROR_OUT_OF_MEMORY";
    case VRP_ERROR_BUFFER_TOO_SMALL: return "VRP_ERROR_BUFFER_TOO_SMALL";
    case VRP_ERROR_DECODE: return "VRP_ERROR_DECODE";
    case VRP_ERROR_TRANSPORT: return "VRP_ERROR_TRANSPORT";
    case VRP_ERROR_IO: return "VRP_ERROR_IO";
    case VRP_ERROR_BAD_BUNDLE: return "VRP_ERROR_BAD_BUNDLE";
    case VRP_ERROR_INFERENCE: return "VRP_ERROR_INFERENCE";
    case VRP_ERROR_BAD_FRAME: return "VRP_ERROR_BAD_FRAME";
    case VRP_ERROR_INTERNAL: return "VRP_ERROR_INTERNAL";
    default: return "VRP_ERROR_UNKNOWN";
  }
}
