#include "onnxruntime_info.hpp"

#include <onnxruntime_c_api.h>

namespace vrp {

std::string onnxruntime_version() {
  const OrtApiBase* base = OrtGetApiBase();
  const char* v = base ? base->GetVersionString() : nullptr;
  return v ? v : "unknown";
}

}  // namespace vrp
