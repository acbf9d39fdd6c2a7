find_package(GTest REQUIRED)

add_executable(vrprop_tests
  version_test.cpp
  protocol_vectors_test.cpp
  protocol_encode_test.cpp
  protocol_fuzz_test.cpp
  message_abi_test.cpp
  transport_test.cpp
)
# The tracker stages' tests: one file per stage, <stage>_test.cpp.
file(GLOB VRP_STAGE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stages/*_test.cpp)
target_sources(vrprop_tests PRIVATE ${VRP_STAGE_TESTS})
target_compile_options(vrprop_tests PRIVATE ${VRP_WARNINGS})
target_compile_definitions(vrprop_tests PRIVATE
  VRP_TEST_VERSION_FILE="${CMAKE_CURRENT_SOURCE_DIR}/../../VERSION"
  VRP_TEST_VECTORS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../protocol/vectors"
  VRP_TEST_TRACKING_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/tracking"
  VRP_TEST_CLUTTER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/clutter"
  VRP_TEST_TIES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/ties"
  VRP_TEST_TEMPORAL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/temporal"
  VRP_TEST_PROPS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../samples/props")
# Tests reach internal C++ (the codec) as well as the C ABI: they link the objects, not the .so.
target_link_libraries(vrprop_tests PRIVATE vrprop_objects GTest::gtest_main nlohmann_json::nlohmann_json)
set_target_properties(vrprop_tests PROPERTIES BUILD_RPATH "${VRP_OUTPUT_DIR}")

include(GoogleTest)
gtest_discover_tests(vrprop_tests DISCOVERY_TIMEOUT 30)
