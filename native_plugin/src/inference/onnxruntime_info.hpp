// What the plugin knows about the ONNX Runtime it is linked against.
#pragma once

#include <string>

namespace vrp {

// ONNX Runtime's own version string, e.g. "1.29.0".
std::string onnxruntime_version();

}  // namespace vrp
