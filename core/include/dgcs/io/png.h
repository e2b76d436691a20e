// A small PNG writer (no OpenCV imgcodecs, no libpng): 8-bit gray, gray + alpha, RGB or RGBA,
// non-interlaced, one zlib-compressed IDAT, every scanline with filter type 0 (None).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dgcs {

// The bytes of a PNG file. `pixels` is row-major and interleaved: height rows of
// width * channels bytes, top row first. channels: 1 gray, 2 gray + alpha, 3 RGB, 4 RGBA.
// Throws dgcs::Error for a null pointer, a size <= 0 or too large, or another channel count.
std::string encode_png(int width, int height, int channels, const std::uint8_t* pixels);

// A decoded image: interleaved 8-bit pixels, row-major, top row first.
struct PngImage {
  int width = 0, height = 0, channels = 0;  // channels: 1 gray, 2 gray + alpha, 3 RGB, 4 RGBA
  std::vector<std::uint8_t> pixels;
};

// Reads PNG bytes of the kinds encode_png writes and more: 8-bit, colour types gray, gray +
// alpha, RGB, RGBA, non-interlaced, any of the five scanline filters, IDAT split over chunks.
// Every chunk's CRC is checked. Throws dgcs::Error that says what is wrong for anything else.
PngImage decode_png(const std::string& bytes);

// encode_png, written atomically (write_file_atomic): the file is whole or untouched.
void write_png(const std::string& path, int width, int height, int channels, const std::uint8_t* pixels);

}  // namespace dgcs
