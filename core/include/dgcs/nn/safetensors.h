// The safetensors format (huggingface/safetensors; Python's safetensors and torch read it):
//   8 bytes: N, the header length, unsigned little-endian;
//   N bytes: a UTF-8 JSON object {"NAME": {"dtype": "F32", "shape": [2, 3], "data_offsets": [BEGIN, END]},
//            ..., "__metadata__": {"KEY": "VALUE", ...}} (string values only), possibly padded with
//            trailing spaces;
//   the rest: the data buffer; tensor NAME is bytes [BEGIN, END) of it, row-major, little-endian.
// The writer pads the header with spaces so that the buffer starts 8-byte aligned and lays the
// tensors out in the order given. The reader checks (and names the tensor or field in its message):
// the header length against the file and the limit, JSON syntax, no duplicate keys, known dtypes,
// shapes of non-negative integers, END - BEGIN = element count x item size, offsets in range,
// and that the tensors cover the buffer exactly: no overlap, no hole, nothing after the last.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dgcs/nn/tensor.h"

namespace dgcs::nn {

enum class StDtype { kBool, kU8, kI8, kF8E5M2, kF8E4M3, kI16, kU16, kF16, kBF16, kI32, kU32, kF32, kF64, kI64, kU64 };

const char* st_dtype_name(StDtype dtype);   // "F32", ...
std::size_t st_dtype_size(StDtype dtype);   // bytes per element

struct StTensor {
  std::string name;
  StDtype dtype = StDtype::kF32;
  Shape shape;
  std::string bytes;  // raw little-endian data, numel(shape) * st_dtype_size(dtype) bytes

  static StTensor from_f32(const std::string& name, const Shape& shape, const float* data);
  static StTensor from_f64(const std::string& name, const Shape& shape, const double* data);
  // The values, which must be of that dtype (dgcs::Error naming the tensor otherwise).
  std::vector<float> to_f32() const;
  std::vector<double> to_f64() const;
};

struct SafetensorsFile {
  std::vector<StTensor> tensors;                  // file order
  std::map<std::string, std::string> metadata;    // "__metadata__"
  const StTensor* find(const std::string& name) const;  // nullptr when absent
};

struct SafetensorsLimits {
  std::uint64_t max_header_bytes = 100000000;  // the Python reader's limit
  std::size_t max_rank = 16;
};

// The file's bytes. Throws dgcs::Error on an empty or duplicate name, a name "__metadata__",
// or a tensor whose byte count does not match its shape and dtype.
std::string encode_safetensors(const SafetensorsFile& file);
// Parses and checks a whole file; throws dgcs::Error ("safetensors: ...") saying what is wrong.
SafetensorsFile decode_safetensors(const std::string& bytes, const SafetensorsLimits& limits = {});

// encode_safetensors written atomically (write_file_atomic); read_file + decode_safetensors,
// the path in the message.
void save_safetensors(const std::string& path, const SafetensorsFile& file);
SafetensorsFile load_safetensors(const std::string& path, const SafetensorsLimits& limits = {});

}  // namespace dgcs::nn
