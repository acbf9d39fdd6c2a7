# ONNX Runtime from .deps/onnxruntime (fetched and checksummed by scripts/bootstrap/onnxruntime.sh).
set(VRP_ORT_DIR "${VRP_DEPS_DIR}/onnxruntime")
if(NOT EXISTS "${VRP_ORT_DIR}/include/onnxruntime_c_api.h" OR NOT EXISTS "${VRP_ORT_DIR}/lib/libonnxruntime.so")
  message(FATAL_ERROR "ONNX Runtime not found in ${VRP_ORT_DIR}. Run `make bootstrap` (or scripts/bootstrap/onnxruntime.sh).")
endif()

add_library(vrp::onnxruntime SHARED IMPORTED GLOBAL)
set_target_properties(vrp::onnxruntime PROPERTIES
  IMPORTED_LOCATION "${VRP_ORT_DIR}/lib/libonnxruntime.so"
  IMPORTED_SONAME "libonnxruntime.so.1"
  INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${VRP_ORT_DIR}/include"
  INTERFACE_INCLUDE_DIRECTORIES "${VRP_ORT_DIR}/include")

# Ship the runtime beside libvrprop.so (found through $ORIGIN), under the name its SONAME asks for.
file(MAKE_DIRECTORY "${VRP_OUTPUT_DIR}")
configure_file("${VRP_ORT_DIR}/lib/libonnxruntime.so" "${VRP_OUTPUT_DIR}/libonnxruntime.so.1" COPYONLY)
