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
