# vrprop-track: the headless sample app (reads a recorded sequence, tracks, publishes).
add_executable(vrprop-track vrprop_track.cpp sequence.cpp)
target_link_libraries(vrprop-track PRIVATE vrprop nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(vrprop-track SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_options(vrprop-track PRIVATE ${VRP_WARNINGS})
set_target_properties(vrprop-track PROPERTIES BUILD_RPATH "${VRP_OUTPUT_DIR}")
