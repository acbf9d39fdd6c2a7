/*
 * vrprop.h — the C ABI of the VRProp native plugin.
 *
 * This header is the reference manual. Conventions (learned from OpenXR, zenoh-c, librealsense):
 *  - every public name starts with vrp_ / VRP_;
 *  - every call that can fail returns a vrp_status; VRP_OK is 0, errors are negative;
 *  - vrp_last_error() gives the detailed message of the last failing call on this thread;
 *  - no C++ exception ever crosses this boundary;
 *  - objects are opaque handles, created with *_create(options, &handle) and freed with *_destroy;
 *  - options structs start with their own size so new fields can be appended without breaking
 *    callers compiled against an older header.
 *
 * Thread-safety is stated per function. Functions documented as "any thread" may be called
 * concurrently.
 */
#ifndef VRPROP_H
#define VRPROP_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(VRP_BUILDING_LIBRARY)
#    define VRP_API __declspec(dllexport)
#  else
#    define VRP_API __declspec(dllimport)
#  endif
#else
#  define VRP_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Versions
 * ------------------------------------------------------------------------------------------- */

/** Packs an API version: major in bits 22..31, minor in 12..21, patch in 0..11. */
#define VRP_MAKE_VERSION(major, minor, patch) \
  ((((uint32_t)(major)) << 22) | (((uint32_t)(minor)) << 12) | ((uint32_t)(patch)))
#define VRP_VERSION_MAJOR(v) ((uint32_t)(v) >> 22)
#define VRP_VERSION_MINOR(v) (((uint32_t)(v) >> 12) & 0x3FFu)
#define VRP_VERSION_PATCH(v) ((uint32_t)(v) & 0xFFFu)

/**
 * The ABI version this header describes. Creation functions take it and fail with
 * VRP_ERROR_VERSION_MISMATCH when the library's major version differs, or when the caller's
 * minor version is newer than the library's (the caller would use fields the library lacks).
 */
#define VRP_API_VERSION VRP_MAKE_VERSION(0, 1, 0)

/** The ABI version the loaded library implements. Any thread. */
VRP_API uint32_t vrp_api_version(void);

/** The product version of the loaded library, e.g. "0.1.0" (static storage). Any thread. */
VRP_API const char* vrp_version_string(void);

/**
 * One line naming this build and what it links, e.g.
 * "vrprop 0.1.0 (api 0.1.0; onnxruntime 1.29.0; zenoh 1.10.2)". Static storage. Any thread.
 */
VRP_API const char* vrp_build_info(void);

/**
 * Checks that a caller compiled against `caller_api_version` can use this library.
 * Returns VRP_OK or VRP_ERROR_VERSION_MISMATCH (with vrp_last_error() saying why). Any thread.
 */
VRP_API int32_t vrp_check_api_version(uint32_t caller_api_version);

/* ---------------------------------------------------------------------------------------------
 * Status codes and errors
 * ------------------------------------------------------------------------------------------- */

/** Result of every fallible call. Values are stable across versions; new ones are appended. */
typedef enum vrp_status {
  VRP_OK = 0,
  VRP_ERROR_INVALID_ARGUMENT = -1,  /**< a NULL pointer, a wrong size field, a value out of range */
  VRP_ERROR_VERSION_MISMATCH = -2,  /**< VRP_API_VERSION of the caller is incompatible */
  VRP_ERROR_OUT_OF_MEMORY = -3,
  VRP_ERROR_BUFFER_TOO_SMALL = -4,  /**< a caller buffer cannot hold the result; count says how many */
  VRP_ERROR_DECODE = -5,            /**< a malformed protocol message */
  VRP_ERROR_TRANSPORT = -6,         /**< zenoh failed (session, publisher, subscriber) */
  VRP_ERROR_IO = -7,                /**< a file could not be read or written */
  VRP_ERROR_BAD_BUNDLE = -8,        /**< a prop bundle is missing a file or has a bad field */
  VRP_ERROR_INFERENCE = -9,         /**< ONNX Runtime failed */
  VRP_ERROR_INTERNAL = -100         /**< a bug in the library; the message says where */
} vrp_status;

/** A short constant name for a status, e.g. "VRP_ERROR_DECODE". Never NULL. Any thread. */
VRP_API const char* vrp_status_string(int32_t status);

/**
 * The detailed message of the last call on this thread that failed, or "" if none has.
 * Valid until the next vrp_ call on the same thread. Never NULL.
 */
VRP_API const char* vrp_last_error(void);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* VRPROP_H */
