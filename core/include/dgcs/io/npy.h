// NumPy's .npy and .npz files, so that numpy.load reads what dgcs writes (datasets, samples,
// tau images) and dgcs reads them back: every .npz reader of dgcs picks its entries with
// npz_require / npz_values, which check dtype and shape and name the file and entry in errors.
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

// The arrays of an .npz archive read back (stored entries, as numpy.savez and save_npz write
// them; a compressed one or zip64 is refused), by name without ".npy".
struct NpzFile {
  std::string path;                    // where it was read from: named in every error of npz_require
  std::vector<std::string> names;
  std::vector<std::string> npy_bytes;  // the .npy file of each entry (decode with decode_npy)
  const std::string* find(const std::string& name) const;  // nullptr when there is no such entry
};
// Throws dgcs::Error "PATH: not a readable .npz: WHY" (or read_file's error).
NpzFile read_npz(const std::string& path);

// An extent that npz_require accepts whatever it is.
constexpr std::int64_t kNpyAnyExtent = -1;

// Entry `name` of `z`, decoded. Throws dgcs::Error "PATH: no entry 'NAME'" when it is missing and
// "PATH: entry 'NAME': WHY" when it is not a readable .npy.
NpyArray npz_require(const NpzFile& z, const std::string& name);
// ... of `dtype` and `shape` (its rank, and each extent that is not kNpyAnyExtent). Throws
// dgcs::Error "PATH: entry 'x' must be float64 of shape (*, 28), holds float32 of shape (3, 5)".
NpyArray npz_require(const NpzFile& z, const std::string& name, NpyDtype dtype, const std::vector<std::int64_t>& shape);
// The items of such an entry (T: float, double, std::int32_t, std::uint8_t gives the dtype);
// `shape_out`, when given, receives the entry's shape.
template <class T>
std::vector<T> npz_values(const NpzFile& z, const std::string& name, const std::vector<std::int64_t>& shape,
                          std::vector<std::size_t>* shape_out = nullptr);

// "float32", "float64", "int32", "uint8".
const char* npy_dtype_name(NpyDtype dtype);

}  // namespace dgcs
