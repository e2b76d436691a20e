#include "dgcs/io/png.h"

#include <zlib.h>

#include <cstdlib>
#include <limits>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"

namespace dgcs {
namespace {

void put_u32_be(std::string& out, std::uint32_t v) {
  out.push_back(char((v >> 24) & 0xff));
  out.push_back(char((v >> 16) & 0xff));
  out.push_back(char((v >> 8) & 0xff));
  out.push_back(char(v & 0xff));
}

// Appends one chunk: length, type, data, CRC-32 over type and data.
void put_chunk(std::string& out, const char type[4], const std::string& data) {
  DGCS_CHECK(data.size() <= 0x7fffffffu, "encode_png: a chunk of " + std::to_string(data.size()) +
                                             " bytes is beyond PNG's 2^31 - 1 limit");
  put_u32_be(out, std::uint32_t(data.size()));
  const size_t type_at = out.size();
  out.append(type, 4);
  out.append(data);
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, reinterpret_cast<const Bytef*>(out.data() + type_at), uInt(4 + data.size()));
  put_u32_be(out, std::uint32_t(crc));
}

}  // namespace

std::string encode_png(int width, int height, int channels, const std::uint8_t* pixels) {
  DGCS_CHECK(width > 0 && height > 0, "encode_png: the image size must be positive, got " +
                                          std::to_string(width) + " x " + std::to_string(height));
  DGCS_CHECK(channels >= 1 && channels <= 4,
             "encode_png: channels must be 1 (gray), 2 (gray + alpha), 3 (RGB) or 4 (RGBA), got " +
                 std::to_string(channels));
  DGCS_CHECK(pixels != nullptr, "encode_png: pixels is null");
  const size_t row_bytes = size_t(width) * size_t(channels);
  const size_t raw_bytes = (row_bytes + 1) * size_t(height);  // one filter byte per row
  // zlib's one-shot interface takes uLong sizes; keep far below any limit of it or of PNG.
  DGCS_CHECK(raw_bytes / size_t(height) == row_bytes + 1 && raw_bytes <= (size_t(1) << 31),
             "encode_png: a " + std::to_string(width) + " x " + std::to_string(height) +
                 " image is too large (2 GiB of pixels at most)");

  std::string raw(raw_bytes, '\0');
  for (int r = 0; r < height; ++r) {
    char* row = &raw[size_t(r) * (row_bytes + 1)];
    row[0] = 0;  // filter type None
    std::copy(pixels + size_t(r) * row_bytes, pixels + size_t(r + 1) * row_bytes, row + 1);
  }
  uLongf z_len = compressBound(uLong(raw.size()));
  std::string z(z_len, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(&z[0]), &z_len, reinterpret_cast<const Bytef*>(raw.data()),
                           uLong(raw.size()), 6);
  DGCS_CHECK(rc == Z_OK, "encode_png: zlib compress2 failed with code " + std::to_string(rc));
  z.resize(z_len);

  static const int kColorType[5] = {-1, 0, 4, 2, 6};  // gray, gray + alpha, RGB, RGBA
  std::string ihdr;
  put_u32_be(ihdr, std::uint32_t(width));
  put_u32_be(ihdr, std::uint32_t(height));
  ihdr.push_back(char(8));                      // bit depth
  ihdr.push_back(char(kColorType[channels]));   // colour type
  ihdr.push_back(char(0));                      // compression: deflate
  ihdr.push_back(char(0));                      // filter method 0
  ihdr.push_back(char(0));                      // no interlace

  std::string out("\x89PNG\r\n\x1a\n", 8);
  put_chunk(out, "IHDR", ihdr);
  put_chunk(out, "IDAT", z);
  put_chunk(out, "IEND", std::string());
  return out;
}

namespace {

std::uint32_t get_u32_be(const std::string& b, size_t at) {
  return std::uint32_t(std::uint8_t(b[at])) << 24 | std::uint32_t(std::uint8_t(b[at + 1])) << 16 |
         std::uint32_t(std::uint8_t(b[at + 2])) << 8 | std::uint32_t(std::uint8_t(b[at + 3]));
}

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

PngImage decode_png(const std::string& bytes) {
  if (bytes.size() < 8 || bytes.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0)
    throw Error("png: not a PNG file (bad signature)");
  PngImage img;
  std::string idat;
  bool have_ihdr = false, have_iend = false;
  size_t at = 8;
  while (at < bytes.size() && !have_iend) {
    if (bytes.size() - at < 12) throw Error("png: truncated chunk at byte " + std::to_string(at));
    const std::uint32_t len = get_u32_be(bytes, at);
    if (len > 0x7fffffffu || bytes.size() - at - 12 < len) throw Error("png: truncated chunk at byte " + std::to_string(at));
    const std::string type = bytes.substr(at + 4, 4);
    uLong crc = crc32(0L, Z_NULL, 0);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + at + 4), uInt(4 + len));
    if (std::uint32_t(crc) != get_u32_be(bytes, at + 8 + len)) throw Error("png: CRC mismatch in chunk '" + type + "'");
    const size_t data = at + 8;
    if (type == "IHDR") {
      if (len != 13) throw Error("png: IHDR has " + std::to_string(len) + " bytes, not 13");
      const std::uint32_t w = get_u32_be(bytes, data), h = get_u32_be(bytes, data + 4);
      const int depth = std::uint8_t(bytes[data + 8]), ctype = std::uint8_t(bytes[data + 9]);
      if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) throw Error("png: bad image size");
      if (depth != 8) throw Error("png: bit depth " + std::to_string(depth) + " is not supported (8 only)");
      static const int kChannels[7] = {1, 0, 3, 0, 2, 0, 4};
      if (ctype > 6 || kChannels[ctype] == 0)
        throw Error("png: colour type " + std::to_string(ctype) + " is not supported (gray, gray + alpha, RGB, RGBA)");
      if (bytes[data + 10] != 0 || bytes[data + 11] != 0) throw Error("png: unknown compression or filter method");
      if (bytes[data + 12] != 0) throw Error("png: interlaced images are not supported");
      img.width = int(w);
      img.height = int(h);
      img.channels = kChannels[ctype];
      have_ihdr = true;
    } else if (type == "IDAT") {
      if (!have_ihdr) throw Error("png: IDAT before IHDR");
      idat.append(bytes, data, len);
    } else if (type == "IEND") {
      have_iend = true;
    } else if (!(type[0] & 0x20)) {
      throw Error("png: unknown critical chunk '" + type + "'");
    }
    at += 12 + size_t(len);
  }
  if (!have_ihdr || !have_iend || idat.empty()) throw Error("png: missing IHDR, IDAT or IEND");

  const size_t row_bytes = size_t(img.width) * size_t(img.channels);
  const size_t raw_bytes = (row_bytes + 1) * size_t(img.height);
  if (raw_bytes > (size_t(1) << 31)) throw Error("png: image too large");
  std::string raw(raw_bytes + 1, '\0');  // one spare byte: a longer stream is an error
  uLongf raw_len = uLongf(raw.size());
  const int rc = uncompress(reinterpret_cast<Bytef*>(&raw[0]), &raw_len, reinterpret_cast<const Bytef*>(idat.data()),
                            uLong(idat.size()));
  if (rc != Z_OK || raw_len != raw_bytes)
    throw Error("png: the image data does not inflate to " + std::to_string(raw_bytes) + " bytes (zlib code " +
                std::to_string(rc) + ")");

  img.pixels.resize(row_bytes * size_t(img.height));
  const int bpp = img.channels;
  for (int r = 0; r < img.height; ++r) {
    const std::uint8_t* in = reinterpret_cast<const std::uint8_t*>(raw.data()) + size_t(r) * (row_bytes + 1);
    std::uint8_t* out = img.pixels.data() + size_t(r) * row_bytes;
    const std::uint8_t* up = r > 0 ? out - row_bytes : nullptr;
    const int filter = in[0];
    ++in;
    for (size_t k = 0; k < row_bytes; ++k) {
      const int a = k >= size_t(bpp) ? out[k - bpp] : 0;
      const int b = up ? up[k] : 0;
      const int c = (up && k >= size_t(bpp)) ? up[k - bpp] : 0;
      int pred;
      switch (filter) {
        case 0: pred = 0; break;
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) / 2; break;
        case 4: pred = paeth(a, b, c); break;
        default: throw Error("png: row " + std::to_string(r) + " has unknown filter type " + std::to_string(filter));
      }
      out[k] = std::uint8_t(in[k] + pred);
    }
  }
  return img;
}

void write_png(const std::string& path, int width, int height, int channels, const std::uint8_t* pixels) {
  write_file_atomic(path, encode_png(width, height, channels, pixels));
}

}  // namespace dgcs
