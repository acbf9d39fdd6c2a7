// Argument checks shared by every C entry point: NULL pointers and the size field of structs.
#pragma once

#include <cstdint>
#include <string>

#include "core/errors.hpp"

namespace vrp {

template <typename T>
T* require(T* p, const char* what) {
  if (p == nullptr) throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(what) + " is NULL");
  return p;
}

// A struct's `size` must cover at least the fields of the first API version that had it
// (`min_size`); larger sizes come from newer callers and are fine.
inline void require_size(uint32_t size, size_t min_size, const char* type) {
  if (size < min_size)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string(type) + ".size is " + std::to_string(size) +
                                                ", expected at least " + std::to_string(min_size) +
                                                " (set it to sizeof(" + type + "))");
}

}  // namespace vrp

#include <algorithm>
#include <cstddef>
#include <cstring>

// The size of a struct's first version: its fields up to and including `last_field` of that
// version. Newer fields are appended, so a caller built against that version passes at least this.
#define VRP_FIRST_VERSION_SIZE(type, last_field) (offsetof(type, last_field) + sizeof(static_cast<type*>(nullptr)->last_field))

namespace vrp {

// An input struct of any size from its first version up: the caller's fields over the defaults
// (fields past the caller's size keep their defaults).
template <typename T>
T read_versioned(const T* in, size_t first_size, const char* type, void (*defaults)(T*)) {
  require(in, type);
  require_size(in->size, first_size, type);
  T out;
  defaults(&out);
  std::memcpy(&out, in, std::min<size_t>(in->size, sizeof(T)));
  out.size = sizeof(T);
  return out;
}

// Fills a caller's struct of any size from its first version up with the defaults: only the fields
// the caller's version has (`size` bytes at most); its size field then says how many were written.
template <typename T>
void init_versioned(T* out, uint32_t size, size_t first_size, const char* type, void (*defaults)(T*)) {
  require(out, type);
  require_size(size, first_size, type);
  T full;
  std::memset(&full, 0, sizeof full);  // padding too: what the caller gets is all defaults, byte for byte
  defaults(&full);
  const size_t written = std::min<size_t>(size, sizeof(T));
  std::memcpy(out, &full, written);
  out->size = static_cast<uint32_t>(written);
}

// Writes an output struct into a caller's struct of any size from its first version up: only the
// fields the caller's version has.
template <typename T>
void write_versioned(T* out, const T& value, size_t first_size, const char* type) {
  require(out, type);
  require_size(out->size, first_size, type);
  const uint32_t caller_size = out->size;
  std::memcpy(out, &value, std::min<size_t>(caller_size, sizeof(T)));
  out->size = caller_size;
}

}  // namespace vrp
