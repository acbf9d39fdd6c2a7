add_executable(vrprop_hello hello.c)
target_link_libraries(vrprop_hello PRIVATE vrprop)
set_target_properties(vrprop_hello PROPERTIES C_STANDARD 11 BUILD_RPATH "${VRP_OUTPUT_DIR}")
target_compile_options(vrprop_hello PRIVATE -Wall -Wextra -Werror)
