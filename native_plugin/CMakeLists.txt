cmake_minimum_required(VERSION 3.22)

file(READ "${CMAKE_CURRENT_SOURCE_DIR}/../VERSION" VRP_VERSION_FILE)
string(STRIP "${VRP_VERSION_FILE}" VRP_VERSION)
project(vrprop VERSION ${VRP_VERSION} LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(VRP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VRP_BUILD_TESTS "Build the gtest suite" ON)
set(VRP_DEPS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../.deps" CACHE PATH "Fetched third-party files (scripts/bootstrap)")

# Line tables only in the default build: enough for stack traces and profilers, while full debug info
# of the Eigen-heavy stages made the library 95 MB instead of 35 and a fifth of the build's time.
# (CMAKE_BUILD_TYPE=Debug keeps full debug info.)
add_compile_options($<$<CONFIG:RelWithDebInfo>:-g1>)

if(VRP_SANITIZE)
  # -O1 after the build type's flags, as ASan's authors advise: at -O0 one tracker test ran for two minutes.
  # -g1: line tables only, enough for the reports' stack traces; full debug info of the Eigen-heavy
  # stages made the build most of the sanitized suite's time.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -O1 -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

# Everything built here lands in one folder, so libvrprop.so finds its neighbours through $ORIGIN.
set(VRP_OUTPUT_DIR "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${VRP_OUTPUT_DIR}")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(OnnxRuntime)
include(ZenohShim)

# Warnings are errors on our own code only; third-party headers are included as SYSTEM.
set(VRP_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)

# One set of objects: the shared library exports its C ABI, the tests also reach internal C++.
add_library(vrprop_objects OBJECT
  src/core/errors.cpp
  src/core/version.cpp
  src/inference/onnxruntime_info.cpp
  src/protocol/abi_convert.cpp
  src/protocol/codec.cpp
  src/protocol/message_abi.cpp
  src/transport/publisher.cpp
  src/transport/session.cpp
  src/transport/subscriber.cpp
)
# The tracker's stages, one folder each (src/<stage>/), named as the Python reference's modules.
file(GLOB VRP_STAGE_SOURCES CONFIGURE_DEPENDS
  src/bundle/*.cpp src/segment/*.cpp src/region/*.cpp src/crop/*.cpp src/network/*.cpp
  src/position/*.cpp src/refine/*.cpp src/agreement/*.cpp src/localisation/*.cpp src/white_balance/*.cpp src/temporal/*.cpp src/tracker/*.cpp)
target_sources(vrprop_objects PRIVATE ${VRP_STAGE_SOURCES})
target_include_directories(vrprop_objects PUBLIC include src)
target_compile_options(vrprop_objects PRIVATE ${VRP_WARNINGS})
target_compile_definitions(vrprop_objects PRIVATE VRP_BUILDING_LIBRARY VRP_VERSION_STRING="${VRP_VERSION}")
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(nlohmann_json 3.10 REQUIRED)
target_link_libraries(vrprop_objects PUBLIC vrp::onnxruntime vrp::zenoh_shim Eigen3::Eigen ${OpenCV_LIBS}
  nlohmann_json::nlohmann_json)
target_include_directories(vrprop_objects SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
set_target_properties(vrprop_objects PROPERTIES
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(vrprop SHARED)
target_link_libraries(vrprop PRIVATE vrprop_objects)
target_include_directories(vrprop PUBLIC include)
set_target_properties(vrprop PROPERTIES BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN")
# Only vrp_* leaves the library: the Rust shim's and the C++ runtime's symbols stay inside.
target_link_options(vrprop PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:--no-undefined"
  "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/cmake/exports.map")
set_target_properties(vrprop PROPERTIES LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cmake/exports.map")

if(VRP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Samples that link the plugin live in samples/; they build with it.
add_subdirectory(../samples/hello "${CMAKE_BINARY_DIR}/samples/hello")
add_subdirectory(../samples/scripted_publisher "${CMAKE_BINARY_DIR}/samples/scripted_publisher")
add_subdirectory(../samples/headless "${CMAKE_BINARY_DIR}/samples/headless")
