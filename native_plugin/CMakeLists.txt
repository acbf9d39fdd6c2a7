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

# AddressSanitizer + UndefinedBehaviorSanitizer: -O1 after the build type's flags, as ASan's authors
# advise (at -O0 one tracker test ran for two minutes); -g1, line tables, enough for the reports' stack
# traces. Used by vrprop_objects_sanitized (`make test-asan`), or by everything with VRP_SANITIZE.
set(VRP_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -O1 -g1)
set(VRP_SANITIZER_LINK_FLAGS -fsanitize=address,undefined)
if(VRP_SANITIZE)
  add_compile_options(${VRP_SANITIZER_FLAGS})
  add_link_options(${VRP_SANITIZER_LINK_FLAGS})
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

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(nlohmann_json 3.10 REQUIRED)

# What the library's objects (and the tests, which reach internal C++) compile and link against.
add_library(vrprop_deps INTERFACE)
target_include_directories(vrprop_deps INTERFACE include src)
target_include_directories(vrprop_deps SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vrprop_deps INTERFACE vrp::onnxruntime vrp::zenoh_shim Eigen3::Eigen ${OpenCV_LIBS}
  nlohmann_json::nlohmann_json)
# One allocator for Eigen's heap matrices in every object, sanitized or not: Eigen takes glibc's malloc
# as aligned only outside ASan, and a matrix allocated one way and freed the other is a bad free.
target_compile_definitions(vrprop_deps INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=0)

set(VRP_SOURCES
  src/core/errors.cpp
  src/core/version.cpp
  src/core/workers.cpp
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

# The slowest file to compile (Eigen's fixed-size normal equations) first: ninja starts files in this
# order, and the others then build beside it rather than after it (the sanitized build 137 -> 115 s).
set(VRP_SLOWEST_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/refine/refine.cpp)
list(REMOVE_ITEM VRP_STAGE_SOURCES ${VRP_SLOWEST_SOURCE})

# The library's objects: the shared library exports their C ABI, the tests also reach internal C++.
function(vrp_add_library_objects name)
  add_library(${name} OBJECT ${VRP_SLOWEST_SOURCE} ${VRP_SOURCES} ${VRP_STAGE_SOURCES})
  target_link_libraries(${name} PUBLIC vrprop_deps)
  target_compile_options(${name} PRIVATE ${VRP_WARNINGS})
  target_compile_definitions(${name} PRIVATE VRP_BUILDING_LIBRARY VRP_VERSION_STRING="${VRP_VERSION}")
  set_target_properties(${name} PROPERTIES
    C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()
vrp_add_library_objects(vrprop_objects)
# The same objects under the sanitizers, for the sanitized test binary only (built by `make test-asan`).
vrp_add_library_objects(vrprop_objects_sanitized)
target_compile_options(vrprop_objects_sanitized PRIVATE ${VRP_SANITIZER_FLAGS})
set_target_properties(vrprop_objects_sanitized PROPERTIES EXCLUDE_FROM_ALL ON)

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
