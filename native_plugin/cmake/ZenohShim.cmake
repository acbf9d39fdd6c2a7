# Builds the Rust zenoh shim with cargo and exposes it as vrp::zenoh_shim (a static library).
# cargo decides itself what is out of date, so it runs on every build; a no-op run takes ~0.1 s.
find_program(CARGO cargo HINTS "$ENV{HOME}/.cargo/bin" REQUIRED)

set(VRP_SHIM_DIR "${CMAKE_CURRENT_SOURCE_DIR}/zenoh_shim")
# Shared by every CMake build folder (plain, sanitized): the Rust shim is built once.
set(VRP_CARGO_TARGET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../build/cargo" CACHE PATH "cargo target folder of the zenoh shim")
set(VRP_SHIM_LIB "${VRP_CARGO_TARGET_DIR}/release/libvrprop_zenoh_shim.a")

add_custom_target(zenoh_shim_cargo
  COMMAND "${CARGO}" build --release --locked --manifest-path "${VRP_SHIM_DIR}/Cargo.toml"
          --target-dir "${VRP_CARGO_TARGET_DIR}"
  BYPRODUCTS "${VRP_SHIM_LIB}"
  WORKING_DIRECTORY "${VRP_SHIM_DIR}"
  COMMENT "cargo build (zenoh shim)"
  USES_TERMINAL)

add_library(vrp::zenoh_shim STATIC IMPORTED GLOBAL)
set_target_properties(vrp::zenoh_shim PROPERTIES
  IMPORTED_LOCATION "${VRP_SHIM_LIB}"
  # rustc --print native-static-libs for this crate on Debian 12.
  INTERFACE_LINK_LIBRARIES "dl;gcc_s;util;rt;pthread;m;c")
# No target dependency on zenoh_shim_cargo: that would hold every compile step back until cargo is done.
# The link steps need the .a, which ninja knows zenoh_shim_cargo makes (BYPRODUCTS), so only they wait,
# and on a fresh clone C++ compiles while cargo still builds the shim.
