/* The C ABI of our Rust zenoh shim (native_plugin/zenoh_shim). Internal to the plugin:
 * C and C# clients use vrprop.h, never these. Keep in sync with zenoh_shim/src/lib.rs. */
#ifndef VRPROP_ZENOH_SHIM_H
#define VRPROP_ZENOH_SHIM_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define VRPZ_ABI_VERSION 1u

uint32_t vrpz_abi_version(void);
/* zenoh crate version the shim was built with; static storage, NULL only on an internal panic. */
const char* vrpz_zenoh_version(void);

#ifdef __cplusplus
}
#endif

#endif
