find_package(GTest REQUIRED)

# The tests' objects, compiled once and linked twice: with the library's objects into vrprop_tests, and
# with the sanitized ones into vrprop_tests_sanitized.
add_library(vrprop_test_objects OBJECT
  version_test.cpp
  workers_test.cpp
  protocol_vectors_test.cpp
  protocol_encode_test.cpp
  protocol_fuzz_test.cpp
  message_abi_test.cpp
  transport_test.cpp
)
# The tracker stages' tests: one file per stage, <stage>_test.cpp.
file(GLOB VRP_STAGE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stages/*_test.cpp)
target_sources(vrprop_test_objects PRIVATE ${VRP_STAGE_TESTS})
target_compile_options(vrprop_test_objects PRIVATE ${VRP_WARNINGS})
target_compile_definitions(vrprop_test_objects PRIVATE
  VRP_TEST_VERSION_FILE="${CMAKE_CURRENT_SOURCE_DIR}/../../VERSION"
  VRP_TEST_VECTORS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../protocol/vectors"
  VRP_TEST_TRACKING_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/tracking"
  VRP_TEST_CLUTTER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/clutter"
  VRP_TEST_TIES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/ties"
  VRP_TEST_WIDER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/wider"
  VRP_TEST_FOLLOWED_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/followed"
  VRP_TEST_KEPT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/kept"
  VRP_TEST_TEMPORAL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/temporal"
  VRP_TEST_PROPS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../../samples/props")
target_link_libraries(vrprop_test_objects PRIVATE vrprop_deps GTest::gtest)

# Tests reach internal C++ (the codec) as well as the C ABI: they link the objects, not the .so.
add_executable(vrprop_tests $<TARGET_OBJECTS:vrprop_objects> $<TARGET_OBJECTS:vrprop_test_objects>)
target_link_libraries(vrprop_tests PRIVATE vrprop_deps GTest::gtest_main)
set_target_properties(vrprop_tests PROPERTIES BUILD_RPATH "${VRP_OUTPUT_DIR}")

# `make test-asan`: the same tests against the library instrumented by ASan/UBSan. The tests' own code
# runs uninstrumented; the library's objects come first on the link line, so where both hold a copy
# of an inline function, the instrumented one is kept.
add_executable(vrprop_tests_sanitized $<TARGET_OBJECTS:vrprop_objects_sanitized> $<TARGET_OBJECTS:vrprop_test_objects>)
target_link_libraries(vrprop_tests_sanitized PRIVATE vrprop_deps GTest::gtest_main)
target_link_options(vrprop_tests_sanitized PRIVATE ${VRP_SANITIZER_LINK_FLAGS})
set_target_properties(vrprop_tests_sanitized PROPERTIES BUILD_RPATH "${VRP_OUTPUT_DIR}" EXCLUDE_FROM_ALL ON)

include(GoogleTest)
gtest_discover_tests(vrprop_tests DISCOVERY_TIMEOUT 30)
