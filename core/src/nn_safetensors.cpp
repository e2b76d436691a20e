#include "dgcs/nn/safetensors.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "dgcs/error.h"
#include "nn_json_error.h"
#include "dgcs/io/atomic_file.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "dgcs/nn/safetensors: copies host memory as little-endian data; a big-endian host needs byte swapping here"
#endif

namespace dgcs::nn {

namespace {

using json = nlohmann::json;


struct DtypeInfo {
  StDtype dtype;
  const char* name;
  std::size_t size;
};
constexpr DtypeInfo kDtypes[] = {
    {StDtype::kBool, "BOOL", 1}, {StDtype::kU8, "U8", 1},     {StDtype::kI8, "I8", 1},
    {StDtype::kF8E5M2, "F8_E5M2", 1}, {StDtype::kF8E4M3, "F8_E4M3", 1}, {StDtype::kI16, "I16", 2},
    {StDtype::kU16, "U16", 2},   {StDtype::kF16, "F16", 2},   {StDtype::kBF16, "BF16", 2},
    {StDtype::kI32, "I32", 4},   {StDtype::kU32, "U32", 4},   {StDtype::kF32, "F32", 4},
    {StDtype::kF64, "F64", 8},   {StDtype::kI64, "I64", 8},   {StDtype::kU64, "U64", 8},
};

// A string as a JSON literal, for messages (escaped; invalid UTF-8 replaced, never thrown on).
std::string quoted(const std::string& s) { return json(s).dump(-1, ' ', false, json::error_handler_t::replace); }

[[noreturn]] void fail(const std::string& what) { throw Error("safetensors: " + what); }

constexpr std::uint64_t kMaxCount = std::uint64_t(1) << 62;

// numel * itemsize, or fail naming the tensor.
std::uint64_t byte_count(const std::string& name, const Shape& shape, std::size_t itemsize) {
  std::uint64_t n = 1;
  for (std::int64_t d : shape) {
    if (d < 0) fail("tensor " + quoted(name) + ": negative dimension");
    if (d != 0 && n > kMaxCount / std::uint64_t(d)) fail("tensor " + quoted(name) + ": shape " + shape_str(shape) + " is too large");
    n *= std::uint64_t(d);
  }
  if (n > kMaxCount / itemsize) fail("tensor " + quoted(name) + ": shape " + shape_str(shape) + " is too large");
  return n * itemsize;
}

}  // namespace

const char* st_dtype_name(StDtype dtype) {
  for (const DtypeInfo& d : kDtypes)
    if (d.dtype == dtype) return d.name;
  throw Error("safetensors: unknown dtype " + std::to_string(int(dtype)));
}

std::size_t st_dtype_size(StDtype dtype) {
  for (const DtypeInfo& d : kDtypes)
    if (d.dtype == dtype) return d.size;
  throw Error("safetensors: unknown dtype " + std::to_string(int(dtype)));
}

StTensor StTensor::from_f32(const std::string& name, const Shape& shape, const float* data) {
  StTensor t;
  t.name = name;
  t.dtype = StDtype::kF32;
  t.shape = shape;
  const std::uint64_t n = byte_count(name, shape, 4);
  DGCS_CHECK(data != nullptr || n == 0, "StTensor::from_f32: null data for tensor " + name);
  t.bytes.assign(reinterpret_cast<const char*>(data), std::size_t(n));
  return t;
}

StTensor StTensor::from_f64(const std::string& name, const Shape& shape, const double* data) {
  StTensor t;
  t.name = name;
  t.dtype = StDtype::kF64;
  t.shape = shape;
  const std::uint64_t n = byte_count(name, shape, 8);
  DGCS_CHECK(data != nullptr || n == 0, "StTensor::from_f64: null data for tensor " + name);
  t.bytes.assign(reinterpret_cast<const char*>(data), std::size_t(n));
  return t;
}

std::vector<float> StTensor::to_f32() const {
  if (dtype != StDtype::kF32) fail("tensor " + quoted(name) + ": dtype " + st_dtype_name(dtype) + ", expected F32");
  if (bytes.size() != byte_count(name, shape, 4)) fail("tensor " + quoted(name) + ": byte count does not match its shape");
  std::vector<float> v(bytes.size() / 4);
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), bytes.size());
  return v;
}

std::vector<double> StTensor::to_f64() const {
  if (dtype != StDtype::kF64) fail("tensor " + quoted(name) + ": dtype " + st_dtype_name(dtype) + ", expected F64");
  if (bytes.size() != byte_count(name, shape, 8)) fail("tensor " + quoted(name) + ": byte count does not match its shape");
  std::vector<double> v(bytes.size() / 8);
  if (!v.empty()) std::memcpy(v.data(), bytes.data(), bytes.size());
  return v;
}

const StTensor* SafetensorsFile::find(const std::string& name) const {
  for (const StTensor& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

std::string encode_safetensors(const SafetensorsFile& file) {
  json header = json::object();
  std::set<std::string> names;
  std::uint64_t at = 0;
  for (const StTensor& t : file.tensors) {
    if (t.name.empty()) fail("a tensor has an empty name");
    if (t.name == "__metadata__") fail("a tensor may not be named \"__metadata__\"");
    if (!names.insert(t.name).second) fail("two tensors are named " + quoted(t.name));
    const std::uint64_t n = byte_count(t.name, t.shape, st_dtype_size(t.dtype));
    if (t.bytes.size() != n)
      fail("tensor " + quoted(t.name) + ": " + std::to_string(t.bytes.size()) + " bytes, but shape " + shape_str(t.shape) +
           " of " + st_dtype_name(t.dtype) + " needs " + std::to_string(n));
    header[t.name] = json{{"dtype", st_dtype_name(t.dtype)}, {"shape", t.shape}, {"data_offsets", {at, at + n}}};
    at += n;
  }
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;
  std::string h;
  try {
    h = header.dump();
  } catch (const json::type_error&) {
    fail("a tensor name or metadata string is not valid UTF-8");
  }
  while ((8 + h.size()) % 8 != 0) h += ' ';
  std::string out;
  out.reserve(8 + h.size() + std::size_t(at));
  const std::uint64_t len = h.size();
  for (int i = 0; i < 8; ++i) out += char((len >> (8 * i)) & 0xffu);
  out += h;
  for (const StTensor& t : file.tensors) out += t.bytes;
  return out;
}

SafetensorsFile decode_safetensors(const std::string& bytes, const SafetensorsLimits& limits) {
  if (bytes.size() < 8)
    fail("the file has " + std::to_string(bytes.size()) + " bytes, fewer than the 8 of the header length (truncated?)");
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= std::uint64_t(std::uint8_t(bytes[std::size_t(i)])) << (8 * i);
  if (n > limits.max_header_bytes)
    fail("header length " + std::to_string(n) + " exceeds the limit of " + std::to_string(limits.max_header_bytes) + " bytes (not a safetensors file?)");
  if (n > bytes.size() - 8)
    fail("header length " + std::to_string(n) + " runs past the end of the file (" + std::to_string(bytes.size()) + " bytes: truncated?)");
  if (n < 2 || bytes[8] != '{') fail("the header does not start with '{' (not a safetensors file?)");
  const std::string text = bytes.substr(8, std::size_t(n));
  const std::uint64_t buffer_size = bytes.size() - 8 - n;

  // Duplicate keys would silently keep one value: refused. A safetensors header nests 3 deep.
  std::vector<std::set<std::string>> keys;
  json::parser_callback_t cb = [&](int depth, json::parse_event_t event, json& parsed) -> bool {
    if (depth > 3) fail("header: nested deeper than a safetensors header is");
    if (event == json::parse_event_t::object_start) keys.emplace_back();
    if (event == json::parse_event_t::object_end && !keys.empty()) keys.pop_back();
    if (event == json::parse_event_t::key && !keys.empty() && !keys.back().insert(parsed.get<std::string>()).second)
      fail("header: duplicate key " + quoted(parsed.get<std::string>()));
    return true;
  };
  json header;
  try {
    header = json::parse(text, cb);
  } catch (const json::exception& e) {
    fail("header: " + json_error(e) + " of the header (invalid JSON or UTF-8)");
  }
  if (!header.is_object()) fail("header: not a JSON object");

  struct Entry {
    std::uint64_t begin, end;
    StTensor t;
  };
  std::vector<Entry> entries;
  SafetensorsFile out;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const json& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail("__metadata__: not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail("__metadata__." + quoted(m.key()) + ": value is not a string");
        out.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string tn = "tensor " + quoted(name);
    if (name.empty()) fail("a tensor has an empty name");
    if (!v.is_object()) fail(tn + ": not an object");
    for (auto f = v.begin(); f != v.end(); ++f)
      if (f.key() != "dtype" && f.key() != "shape" && f.key() != "data_offsets") fail(tn + ": unknown field " + quoted(f.key()));
    for (const char* f : {"dtype", "shape", "data_offsets"})
      if (!v.contains(f)) fail(tn + ": field \"" + f + "\" is missing");
    Entry e;
    e.t.name = name;
    if (!v["dtype"].is_string()) fail(tn + ": dtype is not a string");
    const std::string dt = v["dtype"].get<std::string>();
    bool found = false;
    for (const DtypeInfo& d : kDtypes)
      if (dt == d.name) e.t.dtype = d.dtype, found = true;
    if (!found) fail(tn + ": unknown dtype " + quoted(dt));
    const json& shape = v["shape"];
    if (!shape.is_array()) fail(tn + ": shape is not an array");
    if (shape.size() > limits.max_rank) fail(tn + ": rank " + std::to_string(shape.size()) + " exceeds the limit " + std::to_string(limits.max_rank));
    for (const json& d : shape) {
      if (!d.is_number_unsigned() || d.get<std::uint64_t>() > kMaxCount) fail(tn + ": shape holds something other than a dimension (a non-negative integer)");
      e.t.shape.push_back(std::int64_t(d.get<std::uint64_t>()));
    }
    const json& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      fail(tn + ": data_offsets is not a pair of non-negative integers");
    e.begin = off[0].get<std::uint64_t>();
    e.end = off[1].get<std::uint64_t>();
    if (e.begin > e.end) fail(tn + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) + "] end before they begin");
    if (e.end > buffer_size)
      fail(tn + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) + "] run past the data buffer (" +
           std::to_string(buffer_size) + " bytes: truncated?)");
    const std::uint64_t need = byte_count(name, e.t.shape, st_dtype_size(e.t.dtype));
    if (e.end - e.begin != need)
      fail(tn + ": data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) + "] hold " + std::to_string(e.end - e.begin) +
           " bytes, but shape " + shape_str(e.t.shape) + " of " + dt + " needs " + std::to_string(need));
    entries.push_back(std::move(e));
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end != b.end ? a.end < b.end : a.t.name < b.t.name;
  });
  std::uint64_t cursor = 0;
  const std::string* prev = nullptr;
  for (const Entry& e : entries) {
    if (e.begin < cursor)
      fail("tensor " + quoted(e.t.name) + " (bytes [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
           ")) overlaps tensor " + quoted(*prev));
    if (e.begin > cursor)
      fail("bytes [" + std::to_string(cursor) + ", " + std::to_string(e.begin) + ") of the data buffer belong to no tensor (before tensor " +
           quoted(e.t.name) + ")");
    cursor = e.end;
    prev = &e.t.name;
  }
  if (cursor != buffer_size)
    fail("the data buffer has " + std::to_string(buffer_size - cursor) + " bytes after the last tensor that belong to no tensor");
  const std::size_t base = 8 + std::size_t(n);
  for (Entry& e : entries) {
    e.t.bytes = bytes.substr(base + std::size_t(e.begin), std::size_t(e.end - e.begin));
    out.tensors.push_back(std::move(e.t));
  }
  return out;
}

void save_safetensors(const std::string& path, const SafetensorsFile& file) { write_file_atomic(path, encode_safetensors(file)); }

SafetensorsFile load_safetensors(const std::string& path, const SafetensorsLimits& limits) {
  const std::string bytes = read_file(path);
  try {
    return decode_safetensors(bytes, limits);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

}  // namespace dgcs::nn
