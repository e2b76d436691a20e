// NumPy's .npy and .npz files, so that numpy.load reads what dgcs writes (datasets, samples,
// tau images) and dgcs reads them back.
// .npy: format version 1.0, little-endian, C (row-major) order, the header padded with spaces
// to a multiple of 64 bytes and ended by '\n' (numpy's own layout).
// .npz: a zip archive of .npy entries, stored without compression (numpy.savez's layout); the
// CRC-32 of each entry from zlib. No zip64: every entry and the whole archive under 4 GiB.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dgcs {

enum class NpyDtype { kFloat32, kFloat64, kInt32, kUInt8 };

std::size_t npy_itemsize(NpyDtype dtype);   // 4, 8, 4, 1
const char* npy_descr(NpyDtype dtype);      // "<f4", "<f8", "<i4", "|u1"
std::size_t npy_count(const std::vector<std::size_t>& shape);  // product; 1 for shape {}; throws on overflow

// An .npy file's bytes for an array of `shape` (row-major); `data` holds npy_count(shape) items.
// shape {} is a 0-d array (one item). Throws dgcs::Error on a null `data` with items to write.
std::string encode_npy(NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data);
inline std::string encode_npy(const std::vector<std::size_t>& shape, const float* data) { return encode_npy(NpyDtype::kFloat32, shape, data); }
inline std::string encode_npy(const std::vector<std::size_t>& shape, const double* data) { return encode_npy(NpyDtype::kFloat64, shape, data); }
inline std::string encode_npy(const std::vector<std::size_t>& shape, const std::int32_t* data) { return encode_npy(NpyDtype::kInt32, shape, data); }
inline std::string encode_npy(const std::vector<std::size_t>& shape, const std::uint8_t* data) { return encode_npy(NpyDtype::kUInt8, shape, data); }

// encode_npy, written atomically (write_file_atomic).
void save_npy(const std::string& path, NpyDtype dtype, const std::vector<std::size_t>& shape, const void* data);
inline void save_npy(const std::string& path, const std::vector<std::size_t>& shape, const float* data) { save_npy(path, NpyDtype::kFloat32, shape, data); }
inline void save_npy(const std::string& path, const std::vector<std::size_t>& shape, const double* data) { save_npy(path, NpyDtype::kFloat64, shape, data); }
inline void save_npy(const std::string& path, const std::vector<std::size_t>& shape, const std::int32_t* data) { save_npy(path, NpyDtype::kInt32, shape, data); }
inline void save_npy(const std::string& path, const std::vector<std::size_t>& shape, const std::uint8_t* data) { save_npy(path, NpyDtype::kUInt8, shape, data); }

// An array read back: its dtype, shape and raw little-endian bytes (row-major).
struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<std::size_t> shape;
  std::string bytes;
  std::size_t count() const { return npy_count(shape); }
  // The items as T, which must match dtype (float, double, std::int32_t, std::uint8_t;
  // dgcs::Error otherwise). Defined for those four types only.
  template <class T> std::vector<T> values() const;
};

// Reads .npy bytes (format 1.0, 2.0 or 3.0; the four dtypes above, little-endian or '|';
// C order only). Throws dgcs::Error that says what is wrong for anything else.
NpyArray decode_npy(const std::string& bytes);
NpyArray load_npy(const std::string& path);

// One entry of an .npz archive; numpy.load(path)[name] gives the array. `name` is the key
// (".npy" is appended for the file inside the archive): printable ASCII, no backslash, unique.
struct NpzEntry {
  std::string name;
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<std::size_t> shape;
  const void* data = nullptr;   // npy_count(shape) items, not owned
};

std::string encode_npz(const std::vector<NpzEntry>& entries);
void save_npz(const std::string& path, const std::vector<NpzEntry>& entries);  // atomic

}  // namespace dgcs
