#include "dgcs/io/npy.h"

#include <zlib.h>

#include <cstring>
#include <set>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "dgcs/io/npy: writes host memory as little-endian data; a big-endian host needs byte swapping here"
#endif

namespace dgcs {

std::size_t npy_itemsize(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kFloat32: return 4;
    case NpyDtype::kFloat64: return 8;
    case NpyDtype::kInt32: return 4;
    case NpyDtype::kUInt8: return 1;
  }
  throw Error("npy: unknown dtype " + std::to_string(int(dtype)));
}

const char* npy_descr(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kFloat32: return "<f4";
    case NpyDtype::kFloat64: return "<f8";
    case NpyDtype::kInt32: return "<i4";
    case NpyDtype::kUInt8: return "|u1";
  }
  throw Error("npy: unknown dtype " + std::to_string(int(dtype)));
}

std::size_t npy_count(const std::vector<std::size_t>& shape) {
  std::size_t n = 1;
  for (std::size_t d : shape) {
    if (d != 0 && n > (std::size_t(1) << 62) / d) throw Error("npy: the shape's item count overflows");
    n *= d;
  }
  return n;
}

namespace {

std::string shape_repr(const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

size_t data_bytes(NpyDtype dtype, const std::vector<std::size_t>& shape) {
  const size_t n = npy_count(shape), w = npy_itemsize(dtype);
  if (n > (std::size_t(1) << 62) / w) throw Error("npy: the array's byte count overflows");
  return n * w;
}

void put_u16(std::string& out, unsigned v) {
  out.push_back(char(v & 0xff));
  out.push_back(char((v >> 8) & 0xff));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
}
std::uint32_t get_u16(const std::string& b, size_t at) {
  return std::uint32_t(std::uint8_t(b[at])) | std::uint32_t(std::uint8_t(b[at + 1])) << 8;
}
std::uint32_t get_u32(const std::string& b, size_t at) {
  return get_u16(b, at) | get_u16(b, at + 2) << 16;
}

// A tiny reader of the header's Python literal: {'key': value, ...} with string, True/False
// and tuple-of-int values, which is all numpy writes there.
class HeaderParser {
 public:
  explicit HeaderParser(const std::string& text) : t_(text) {}

  void parse(std::string* descr, bool* fortran, std::vector<std::size_t>* shape, bool* has_descr,
             bool* has_fortran, bool* has_shape) {
    skip();
    expect('{');
    while (true) {
      skip();
      if (peek() == '}') { ++i_; break; }
      const std::string key = string_literal();
      skip();
      expect(':');
      skip();
      if (key == "descr") { *descr = string_literal(); *has_descr = true; }
      else if (key == "fortran_order") { *fortran = boolean(); *has_fortran = true; }
      else if (key == "shape") { *shape = tuple(); *has_shape = true; }
      else fail("unexpected key '" + key + "'");
      skip();
      if (peek() == ',') { ++i_; continue; }
      skip();
      expect('}');
      break;
    }
    skip();
    if (i_ != t_.size()) fail("trailing characters after the dictionary");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error("npy header: " + what + " at character " + std::to_string(i_) + " of \"" + t_ + "\"");
  }
  char peek() const { return i_ < t_.size() ? t_[i_] : '\0'; }
  void skip() { while (i_ < t_.size() && (t_[i_] == ' ' || t_[i_] == '\n' || t_[i_] == '\t')) ++i_; }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string string_literal() {
    const char q = peek();
    if (q != '\'' && q != '"') fail("expected a string");
    ++i_;
    const size_t start = i_;
    while (i_ < t_.size() && t_[i_] != q) ++i_;
    if (i_ >= t_.size()) fail("unterminated string");
    return t_.substr(start, i_++ - start);
  }
  bool boolean() {
    if (t_.compare(i_, 4, "True") == 0) { i_ += 4; return true; }
    if (t_.compare(i_, 5, "False") == 0) { i_ += 5; return false; }
    fail("expected True or False");
  }
  std::vector<std::size_t> tuple() {
    std::vector<std::size_t> out;
    expect('(');
    while (true) {
      skip();
      if (peek() == ')') { ++i_; return out; }
      if (peek() < '0' || peek() > '9') fail("expected a dimension");
      std::size_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        if (v > (std::size_t(1) << 58)) fail("dimension too large");
        v = v * 10 + std::size_t(t_[i_++] - '0');
      }
      out.push_back(v);
      skip();
      if (peek() == ',') { ++i_; continue; }
      skip();
      expect(')');
      return out;
    }
  }

  const std::string t_;
  size_t i_ = 0;
};

}  // namespace

std::string encode_npy(NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data) {
  const size_t nbytes = data_bytes(dtype, shape);
  DGCS_CHECK(data != nullptr || nbytes == 0, "encode_npy: data is null for an array of shape " + shape_repr(shape));
  std::string dict = std::string("{'descr': '") + npy_descr(dtype) + "', 'fortran_order': False, 'shape': " +
                     shape_repr(shape) + ", }";
  const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
  const size_t unpadded = preamble + dict.size() + 1;  // + '\n'
  const size_t total = (unpadded + 63) / 64 * 64;
  DGCS_CHECK(total - preamble <= 0xffff, "encode_npy: the header of shape " + shape_repr(shape) +
                                             " does not fit format 1.0");
  dict.append(total - unpadded, ' ');
  dict.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  put_u16(out, unsigned(dict.size()));
  out += dict;
  out.append(static_cast<const char*>(data), nbytes);
  return out;
}

void save_npy(const std::string& path, NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data) {
  write_file_atomic(path, encode_npy(dtype, shape, data));
}

NpyArray decode_npy(const std::string& bytes) {
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY", 6) != 0) throw Error("npy: not an .npy file (bad magic)");
  const int major = std::uint8_t(bytes[6]);
  size_t header_len, at;
  if (major == 1) { header_len = get_u16(bytes, 8); at = 10; }
  else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw Error("npy: truncated header");
    header_len = get_u32(bytes, 8);
    at = 12;
  } else {
    throw Error("npy: unsupported format version " + std::to_string(major) + "." + std::to_string(std::uint8_t(bytes[7])));
  }
  if (bytes.size() - at < header_len) throw Error("npy: truncated header");
  std::string descr;
  bool fortran = false, has_descr = false, has_fortran = false, has_shape = false;
  NpyArray a;
  HeaderParser(bytes.substr(at, header_len)).parse(&descr, &fortran, &a.shape, &has_descr, &has_fortran, &has_shape);
  if (!has_descr || !has_fortran || !has_shape) throw Error("npy header: needs 'descr', 'fortran_order' and 'shape'");
  if (fortran) throw Error("npy: Fortran-order arrays are not supported");
  if (descr == "<f4") a.dtype = NpyDtype::kFloat32;
  else if (descr == "<f8") a.dtype = NpyDtype::kFloat64;
  else if (descr == "<i4") a.dtype = NpyDtype::kInt32;
  else if (descr == "|u1" || descr == "<u1") a.dtype = NpyDtype::kUInt8;
  else throw Error("npy: unsupported dtype '" + descr + "' (float32, float64, int32, uint8, little-endian)");
  const size_t nbytes = data_bytes(a.dtype, a.shape);
  const size_t have = bytes.size() - at - header_len;
  if (have != nbytes)
    throw Error("npy: shape " + shape_repr(a.shape) + " of " + descr + " needs " + std::to_string(nbytes) +
                " bytes of data, the file has " + std::to_string(have));
  a.bytes = bytes.substr(at + header_len);
  return a;
}

NpyArray load_npy(const std::string& path) {
  try {
    return decode_npy(read_file(path));
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.find(path) != std::string::npos) throw;
    throw Error(path + ": " + what);
  }
}

namespace {
template <class T> constexpr NpyDtype dtype_of();
template <> constexpr NpyDtype dtype_of<float>() { return NpyDtype::kFloat32; }
template <> constexpr NpyDtype dtype_of<double>() { return NpyDtype::kFloat64; }
template <> constexpr NpyDtype dtype_of<std::int32_t>() { return NpyDtype::kInt32; }
template <> constexpr NpyDtype dtype_of<std::uint8_t>() { return NpyDtype::kUInt8; }
}  // namespace

template <class T>
std::vector<T> NpyArray::values() const {
  if (dtype != dtype_of<T>())
    throw Error(std::string("npy: the array holds ") + npy_descr(dtype) + ", not " + npy_descr(dtype_of<T>()));
  std::vector<T> out(count());
  if (!out.empty()) std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}
template std::vector<float> NpyArray::values<float>() const;
template std::vector<double> NpyArray::values<double>() const;
template std::vector<std::int32_t> NpyArray::values<std::int32_t>() const;
template std::vector<std::uint8_t> NpyArray::values<std::uint8_t>() const;

std::string encode_npz(const std::vector<NpzEntry>& entries) {
  DGCS_CHECK(entries.size() <= 0xffff, "encode_npz: " + std::to_string(entries.size()) +
                                           " entries are more than a zip without zip64 holds (65535)");
  const unsigned kVersion = 20;          // zip 2.0: stored entries
  const unsigned kDosDate = (0 << 9) | (1 << 5) | 1, kDosTime = 0;  // 1980-01-01 00:00: reproducible
  std::string out, central;
  std::set<std::string> names;
  for (const NpzEntry& e : entries) {
    DGCS_CHECK(!e.name.empty(), "encode_npz: an entry has an empty name");
    for (char c : e.name)
      DGCS_CHECK(c >= 0x20 && c < 0x7f && c != '\\',
                 "encode_npz: entry name '" + e.name + "' must be printable ASCII without backslashes");
    DGCS_CHECK(names.insert(e.name).second, "encode_npz: entry name '" + e.name + "' is given twice");
    const std::string file = e.name + ".npy";
    DGCS_CHECK(file.size() <= 0xffff, "encode_npz: entry name '" + e.name.substr(0, 40) + "...' is too long");
    std::string npy;
    try {
      npy = encode_npy(e.dtype, e.shape, e.data);
    } catch (const Error& err) {
      throw Error("encode_npz: entry '" + e.name + "': " + err.what());
    }
    DGCS_CHECK(npy.size() < 0xffffffffu && out.size() < 0xffffffffu - 30 - file.size() - npy.size(),
               "encode_npz: entry '" + e.name + "' takes the archive beyond 4 GiB (no zip64)");
    const std::uint32_t offset = std::uint32_t(out.size());
    uLong crc = crc32(0L, Z_NULL, 0);
    // crc32 takes uInt lengths: feed it in pieces.
    for (size_t at = 0; at < npy.size(); at += (size_t(1) << 30)) {
      const size_t n = std::min(npy.size() - at, size_t(1) << 30);
      crc = crc32(crc, reinterpret_cast<const Bytef*>(npy.data() + at), uInt(n));
    }
    const std::uint32_t size = std::uint32_t(npy.size());

    put_u32(out, 0x04034b50);  // local file header
    put_u16(out, kVersion);
    put_u16(out, 0);           // flags
    put_u16(out, 0);           // method: stored
    put_u16(out, kDosTime);
    put_u16(out, kDosDate);
    put_u32(out, std::uint32_t(crc));
    put_u32(out, size);        // compressed size
    put_u32(out, size);        // uncompressed size
    put_u16(out, unsigned(file.size()));
    put_u16(out, 0);           // extra field length
    out += file;
    out += npy;

    put_u32(central, 0x02014b50);  // central directory header
    put_u16(central, (3u << 8) | kVersion);  // made by: Unix, zip 2.0
    put_u16(central, kVersion);
    put_u16(central, 0);
    put_u16(central, 0);
    put_u16(central, kDosTime);
    put_u16(central, kDosDate);
    put_u32(central, std::uint32_t(crc));
    put_u32(central, size);
    put_u32(central, size);
    put_u16(central, unsigned(file.size()));
    put_u16(central, 0);  // extra
    put_u16(central, 0);  // comment
    put_u16(central, 0);  // disk number start
    put_u16(central, 0);  // internal attributes
    put_u32(central, std::uint32_t(0100644) << 16);  // external: regular file, rw-r--r--
    put_u32(central, offset);
    central += file;
  }
  DGCS_CHECK(out.size() + central.size() < 0xffffffffu, "encode_npz: the archive is beyond 4 GiB (no zip64)");
  const std::uint32_t cd_offset = std::uint32_t(out.size());
  out += central;
  put_u32(out, 0x06054b50);  // end of central directory
  put_u16(out, 0);
  put_u16(out, 0);
  put_u16(out, unsigned(entries.size()));
  put_u16(out, unsigned(entries.size()));
  put_u32(out, std::uint32_t(central.size()));
  put_u32(out, cd_offset);
  put_u16(out, 0);  // comment length
  return out;
}

void save_npz(const std::string& path, const std::vector<NpzEntry>& entries) {
  write_file_atomic(path, encode_npz(entries));
}

// --- .npz (zip) reading: the central directory, stored entries only
namespace {

std::uint32_t u32(const std::string& s, size_t at) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(s.data()) + at;
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
std::uint16_t u16(const std::string& s, size_t at) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(s.data()) + at;
  return std::uint16_t(p[0] | p[1] << 8);
}
}  // namespace

const std::string* NpzFile::find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return &npy_bytes[i];
  return nullptr;
}

NpzFile read_npz(const std::string& path) {
  const std::string z = read_file(path);
  auto bad = [&](const std::string& why) { return Error(path + ": not a readable .npz: " + why); };
  if (z.size() < 22) throw bad("too short");
  size_t eocd = std::string::npos;
  for (size_t i = z.size() - 22 + 1; i-- > 0 && z.size() - i <= 22 + 65535;)
    if (u32(z, i) == 0x06054b50u) { eocd = i; break; }
  if (eocd == std::string::npos) throw bad("no end of central directory");
  const size_t count = u16(z, eocd + 10);
  size_t cd = u32(z, eocd + 16);
  NpzFile out;
  out.path = path;
  for (size_t e = 0; e < count; ++e) {
    if (cd + 46 > z.size() || u32(z, cd) != 0x02014b50u) throw bad("broken central directory");
    const unsigned method = u16(z, cd + 10);
    const size_t csize = u32(z, cd + 20), usize = u32(z, cd + 24);
    const size_t nlen = u16(z, cd + 28), elen = u16(z, cd + 30), clen = u16(z, cd + 32);
    const size_t local = u32(z, cd + 42);
    if (cd + 46 + nlen > z.size()) throw bad("broken central directory");
    std::string name = z.substr(cd + 46, nlen);
    if (method != 0) throw bad("entry '" + name + "' is compressed (use numpy.savez, not savez_compressed)");
    if (csize == 0xffffffffu || local == 0xffffffffu) throw bad("zip64 is not supported");
    if (local + 30 > z.size() || u32(z, local) != 0x04034b50u) throw bad("broken local header of '" + name + "'");
    const size_t data = local + 30 + u16(z, local + 26) + u16(z, local + 28);
    if (data + usize > z.size() || csize != usize) throw bad("entry '" + name + "' runs past the end");
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    out.names.push_back(name);
    out.npy_bytes.push_back(z.substr(data, usize));
    cd += 46 + nlen + elen + clen;
  }
  return out;
}


const char* npy_dtype_name(NpyDtype dtype) {
  switch (dtype) {
    case NpyDtype::kFloat32: return "float32";
    case NpyDtype::kFloat64: return "float64";
    case NpyDtype::kInt32: return "int32";
    case NpyDtype::kUInt8: return "uint8";
  }
  throw Error("npy: unknown dtype " + std::to_string(int(dtype)));
}

NpyArray npz_require(const NpzFile& z, const std::string& name) {
  const std::string* b = z.find(name);
  if (!b) throw Error(z.path + ": no entry '" + name + "'");
  try {
    return decode_npy(*b);
  } catch (const Error& e) {
    throw Error(z.path + ": entry '" + name + "': " + e.what());
  }
}

NpyArray npz_require(const NpzFile& z, const std::string& name, NpyDtype dtype, const std::vector<std::int64_t>& shape) {
  NpyArray a = npz_require(z, name);
  bool ok = a.dtype == dtype && a.shape.size() == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] == kNpyAnyExtent || std::int64_t(a.shape[i]) == shape[i];
  if (!ok) {
    std::string want = "(";
    for (size_t i = 0; i < shape.size(); ++i)
      want += (i ? ", " : "") + (shape[i] == kNpyAnyExtent ? std::string("*") : std::to_string(shape[i]));
    want += shape.size() == 1 ? ",)" : ")";
    throw Error(z.path + ": entry '" + name + "' must be " + npy_dtype_name(dtype) + " of shape " + want + ", holds " +
                npy_dtype_name(a.dtype) + " of shape " + shape_repr(a.shape));
  }
  return a;
}

template <class T>
std::vector<T> npz_values(const NpzFile& z, const std::string& name, const std::vector<std::int64_t>& shape,
                          std::vector<std::size_t>* shape_out) {
  const NpyArray a = npz_require(z, name, dtype_of<T>(), shape);
  if (shape_out) *shape_out = a.shape;
  return a.values<T>();
}
template std::vector<float> npz_values<float>(const NpzFile&, const std::string&, const std::vector<std::int64_t>&, std::vector<std::size_t>*);
template std::vector<double> npz_values<double>(const NpzFile&, const std::string&, const std::vector<std::int64_t>&, std::vector<std::size_t>*);
template std::vector<std::int32_t> npz_values<std::int32_t>(const NpzFile&, const std::string&, const std::vector<std::int64_t>&, std::vector<std::size_t>*);
template std::vector<std::uint8_t> npz_values<std::uint8_t>(const NpzFile&, const std::string&, const std::vector<std::int64_t>&, std::vector<std::size_t>*);

}  // namespace dgcs
