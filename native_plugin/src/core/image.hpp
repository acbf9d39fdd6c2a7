// A caller's colour image read in place (any channel order and row stride): the tracker never
// copies a whole frame to change its layout.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vrp {

struct ColourView {
  const uint8_t* data = nullptr;
  int width = 0, height = 0;
  size_t stride = 0;          // bytes from one row to the next
  int channels = 3;           // 3 (RGB8, BGR8) or 4 (RGBA8, BGRA8)
  int red = 0, green = 1, blue = 2;  // byte offset of each channel within a pixel

  const uint8_t* pixel(int u, int v) const { return data + static_cast<size_t>(v) * stride + static_cast<size_t>(u * channels); }
};

}  // namespace vrp
