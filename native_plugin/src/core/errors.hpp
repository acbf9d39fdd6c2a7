// Internal error plumbing: every C entry point runs its body through vrp::guard, which turns
// C++ exceptions into a vrp_status and a thread-local message. Nothing throws across the ABI.
#pragma once

#include <stdexcept>
#include <string>

#include "vrprop.h"

namespace vrp {

// An error with the status the C ABI should report for it.
class Error : public std::runtime_error {
 public:
  Error(vrp_status status, const std::string& message) : std::runtime_error(message), status_(status) {}
  vrp_status status() const noexcept { return status_; }

 private:
  vrp_status status_;
};

void set_last_error(const std::string& message) noexcept;
void clear_last_error() noexcept;

// Records `message` as this thread's last error and returns `status`.
int32_t fail(vrp_status status, const std::string& message) noexcept;

// Runs `body` (returning void or vrp_status); maps exceptions to statuses.
template <typename Body>
int32_t guard(const char* function, Body&& body) noexcept {
  try {
    clear_last_error();
    body();
    return VRP_OK;
  } catch (const Error& e) {
    return fail(e.status(), std::string(function) + ": " + e.what());
  } catch (const std::bad_alloc&) {
    return fail(VRP_ERROR_OUT_OF_MEMORY, std::string(function) + ": out of memory");
  } catch (const std::exception& e) {
    return fail(VRP_ERROR_INTERNAL, std::string(function) + ": internal error: " + e.what());
  } catch (...) {
    return fail(VRP_ERROR_INTERNAL, std::string(function) + ": internal error: unknown exception");
  }
}

}  // namespace vrp
