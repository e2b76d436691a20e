// The PNG writer: the bytes are a valid PNG (signature, chunk layout, CRCs checked with an
// independent CRC-32, the zlib stream's Adler-32 over filter-0 scanlines), decode back to the
// same pixels, and files are written atomically. The decoder also reads filters 1-4.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/png.h"

namespace {

namespace fs = std::filesystem;

// CRC-32 (ISO 3309, as PNG and zip use it), bit by bit: independent of zlib.
std::uint32_t crc32_ref(const std::string& s, size_t at, size_t n) {
  std::uint32_t c = 0xffffffffu;
  for (size_t i = at; i < at + n; ++i) {
    c ^= std::uint8_t(s[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

std::uint32_t adler32_ref(const std::string& s) {
  std::uint32_t a = 1, b = 0;
  for (unsigned char ch : s) {
    a = (a + ch) % 65521;
    b = (b + a) % 65521;
  }
  return b << 16 | a;
}

std::uint32_t be32(const std::string& s, size_t at) {
  return std::uint32_t(std::uint8_t(s[at])) << 24 | std::uint32_t(std::uint8_t(s[at + 1])) << 16 |
         std::uint32_t(std::uint8_t(s[at + 2])) << 8 | std::uint32_t(std::uint8_t(s[at + 3]));
}
void put_be32(std::string& s, std::uint32_t v) {
  for (int i = 3; i >= 0; --i) s.push_back(char((v >> (8 * i)) & 0xff));
}

struct Chunk {
  std::string type, data;
};

// Splits PNG bytes into chunks, checking each CRC with crc32_ref.
std::vector<Chunk> chunks_of(const std::string& png) {
  std::vector<Chunk> out;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  size_t at = 8;
  while (at + 12 <= png.size()) {
    const std::uint32_t len = be32(png, at);
    EXPECT_LE(at + 12 + len, png.size());
    Chunk c{png.substr(at + 4, 4), png.substr(at + 8, len)};
    EXPECT_EQ(be32(png, at + 8 + len), crc32_ref(png, at + 4, 4 + len)) << "CRC of chunk " << c.type;
    out.push_back(c);
    at += 12 + len;
  }
  EXPECT_EQ(at, png.size()) << "bytes after the last chunk";
  return out;
}

std::vector<std::uint8_t> random_pixels(size_t n, unsigned seed) {
  std::vector<std::uint8_t> p(n);
  std::uint32_t s = seed * 2654435761u + 1;
  for (auto& v : p) {
    s = s * 1664525u + 1013904223u;
    v = std::uint8_t(s >> 24);
  }
  return p;
}

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("dgcs_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(PngEncode, ChunksCrcsAndScanlinesAreValid) {
  const int w = 7, h = 5, ch = 3;
  const auto px = random_pixels(size_t(w) * h * ch, 1);
  const std::string png = dgcs::encode_png(w, h, ch, px.data());
  const auto chunks = chunks_of(png);
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0].type, "IHDR");
  EXPECT_EQ(chunks[1].type, "IDAT");
  EXPECT_EQ(chunks[2].type, "IEND");
  EXPECT_TRUE(chunks[2].data.empty());
  const std::string& ihdr = chunks[0].data;
  ASSERT_EQ(ihdr.size(), 13u);
  EXPECT_EQ(be32(ihdr, 0), std::uint32_t(w));
  EXPECT_EQ(be32(ihdr, 4), std::uint32_t(h));
  EXPECT_EQ(int(ihdr[8]), 8);   // bit depth
  EXPECT_EQ(int(ihdr[9]), 2);   // RGB
  EXPECT_EQ(int(ihdr[10]), 0);  // deflate
  EXPECT_EQ(int(ihdr[11]), 0);  // filter method
  EXPECT_EQ(int(ihdr[12]), 0);  // not interlaced
  // The zlib stream: a valid header, and its Adler-32 is that of the scanlines, each a 0
  // (filter None) followed by the row's bytes.
  const std::string& z = chunks[1].data;
  ASSERT_GE(z.size(), 6u);
  EXPECT_EQ(std::uint8_t(z[0]) & 0x0f, 8) << "deflate";
  EXPECT_EQ((std::uint8_t(z[0]) * 256 + std::uint8_t(z[1])) % 31, 0);
  std::string raw;
  for (int r = 0; r < h; ++r) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(px.data()) + size_t(r) * w * ch, size_t(w) * ch);
  }
  EXPECT_EQ(be32(z, z.size() - 4), adler32_ref(raw));
}

TEST(PngEncode, ColourTypesFollowChannels) {
  const int expected[5] = {-1, 0, 4, 2, 6};
  for (int ch = 1; ch <= 4; ++ch) {
    const auto px = random_pixels(size_t(3) * 2 * ch, ch);
    const auto chunks = chunks_of(dgcs::encode_png(3, 2, ch, px.data()));
    ASSERT_FALSE(chunks.empty());
    EXPECT_EQ(int(chunks[0].data[9]), expected[ch]) << "channels " << ch;
  }
}

TEST(PngEncode, DecodesBackToTheSamePixels) {
  for (int ch = 1; ch <= 4; ++ch) {
    for (auto [w, h] : {std::pair<int, int>{1, 1}, {13, 9}, {640, 3}, {2, 300}}) {
      const auto px = random_pixels(size_t(w) * h * ch, unsigned(w * 31 + h + ch));
      const dgcs::PngImage img = dgcs::decode_png(dgcs::encode_png(w, h, ch, px.data()));
      EXPECT_EQ(img.width, w);
      EXPECT_EQ(img.height, h);
      EXPECT_EQ(img.channels, ch);
      EXPECT_EQ(img.pixels, px) << w << " x " << h << " x " << ch;
    }
  }
}

TEST(PngEncode, CompressesFlatImages) {
  std::vector<std::uint8_t> px(size_t(640) * 480 * 3, 200);
  EXPECT_LT(dgcs::encode_png(640, 480, 3, px.data()).size(), 10000u);
}

TEST(PngEncode, RefusesBadArguments) {
  std::vector<std::uint8_t> px(64, 0);
  EXPECT_THROW(dgcs::encode_png(0, 4, 1, px.data()), dgcs::Error);
  EXPECT_THROW(dgcs::encode_png(4, -1, 1, px.data()), dgcs::Error);
  EXPECT_THROW(dgcs::encode_png(4, 4, 0, px.data()), dgcs::Error);
  EXPECT_THROW(dgcs::encode_png(4, 4, 5, px.data()), dgcs::Error);
  EXPECT_THROW(dgcs::encode_png(4, 4, 3, nullptr), dgcs::Error);
  EXPECT_THROW(dgcs::encode_png(1 << 20, 1 << 20, 4, px.data()), dgcs::Error);  // 4 TiB
  try {
    dgcs::encode_png(4, 4, 7, px.data());
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("channels"), std::string::npos) << e.what();
  }
}

// A PNG made here with "stored" deflate blocks (no compression) and the given filter per row,
// independently of the encoder: the decoder must undo every filter type.
std::string png_with_filters(int w, int h, int ch, const std::vector<std::uint8_t>& px, const std::vector<int>& filters) {
  const size_t rb = size_t(w) * ch;
  std::string raw;
  auto at = [&](int r, long k) -> int { return (r < 0 || k < 0) ? 0 : px[size_t(r) * rb + size_t(k)]; };
  for (int r = 0; r < h; ++r) {
    const int f = filters[size_t(r) % filters.size()];
    raw.push_back(char(f));
    for (size_t k = 0; k < rb; ++k) {
      const int x = at(r, long(k)), a = at(r, long(k) - ch), b = at(r - 1, long(k)), c = at(r - 1, long(k) - ch);
      int pred = 0;
      if (f == 1) pred = a;
      if (f == 2) pred = b;
      if (f == 3) pred = (a + b) / 2;
      if (f == 4) {
        const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
        pred = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
      }
      raw.push_back(char(std::uint8_t(x - pred)));
    }
  }
  std::string z("\x78\x01", 2);  // zlib header, no dictionary, (0x7801 % 31 == 0)
  for (size_t off = 0; off < raw.size(); off += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - off);
    z.push_back(char(off + n >= raw.size() ? 1 : 0));  // BFINAL, BTYPE 00 (stored)
    z.push_back(char(n & 0xff));
    z.push_back(char(n >> 8));
    z.push_back(char(~n & 0xff));
    z.push_back(char((~n >> 8) & 0xff));
    z.append(raw, off, n);
  }
  put_be32(z, adler32_ref(raw));
  auto chunk = [](std::string& out, const std::string& type, const std::string& data) {
    put_be32(out, std::uint32_t(data.size()));
    const size_t t = out.size();
    out += type + data;
    put_be32(out, crc32_ref(out, t, 4 + data.size()));
  };
  std::string ihdr;
  put_be32(ihdr, std::uint32_t(w));
  put_be32(ihdr, std::uint32_t(h));
  const char ctype[5] = {0, 0, 4, 2, 6};
  ihdr += std::string{char(8), ctype[ch], 0, 0, 0};
  std::string out("\x89PNG\r\n\x1a\n", 8);
  chunk(out, "IHDR", ihdr);
  chunk(out, "tEXt", std::string("Comment\0ancillary chunks are skipped", 36));
  chunk(out, "IDAT", z.substr(0, z.size() / 2));  // image data split over two chunks
  chunk(out, "IDAT", z.substr(z.size() / 2));
  chunk(out, "IEND", "");
  return out;
}

TEST(PngDecode, UndoesAllFilterTypes) {
  for (int ch : {1, 3, 4}) {
    const int w = 11, h = 10;
    const auto px = random_pixels(size_t(w) * h * ch, unsigned(ch + 100));
    const dgcs::PngImage img = dgcs::decode_png(png_with_filters(w, h, ch, px, {0, 1, 2, 3, 4}));
    EXPECT_EQ(img.width, w);
    EXPECT_EQ(img.height, h);
    EXPECT_EQ(img.channels, ch);
    EXPECT_EQ(img.pixels, px) << "channels " << ch;
  }
}

TEST(PngDecode, RefusesDamagedFiles) {
  const auto px = random_pixels(48, 5);
  const std::string good = dgcs::encode_png(4, 4, 3, px.data());
  EXPECT_NO_THROW(dgcs::decode_png(good));
  std::string bad_sig = good;
  bad_sig[1] = 'Q';
  EXPECT_THROW(dgcs::decode_png(bad_sig), dgcs::Error);
  std::string bad_crc = good;
  bad_crc[8 + 8 + 13] ^= 1;  // the IHDR's CRC
  try {
    dgcs::decode_png(bad_crc);
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("CRC"), std::string::npos) << e.what();
  }
  EXPECT_THROW(dgcs::decode_png(good.substr(0, good.size() - 5)), dgcs::Error);  // no IEND
  EXPECT_THROW(dgcs::decode_png(good.substr(0, 40)), dgcs::Error);
  EXPECT_THROW(dgcs::decode_png(std::string()), dgcs::Error);
}

TEST(PngWrite, WritesAtomicallyAndReadsBack) {
  const fs::path dir = temp_dir("png");
  const std::string path = (dir / "a.png").string();
  const auto px = random_pixels(size_t(20) * 10 * 4, 9);
  dgcs::write_png(path, 20, 10, 4, px.data());
  const dgcs::PngImage img = dgcs::decode_png(dgcs::read_file(path));
  EXPECT_EQ(img.pixels, px);
  // Overwrite: the new file replaces the old one whole; no temporary file stays behind.
  const auto px2 = random_pixels(size_t(3) * 3, 10);
  dgcs::write_png(path, 3, 3, 1, px2.data());
  EXPECT_EQ(dgcs::decode_png(dgcs::read_file(path)).pixels, px2);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().filename(), "a.png");
  }
  EXPECT_EQ(files, 1);
  // A bad argument leaves the old file as it was.
  EXPECT_THROW(dgcs::write_png(path, 3, 3, 9, px2.data()), dgcs::Error);
  EXPECT_EQ(dgcs::decode_png(dgcs::read_file(path)).pixels, px2);
  EXPECT_THROW(dgcs::write_png((dir / "no" / "such" / "dir.png").string(), 3, 3, 1, px2.data()), dgcs::Error);
  fs::remove_all(dir);
}

}  // namespace
