// SHA-256 (FIPS 180-4), implemented here (small, no new dependency): the checksums of dataset
// shards in the manifest (docs/dataset-format.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace dgcs {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t n);
  void update(const std::string& s) { update(s.data(), s.size()); }
  std::string hex_digest();  // 64 lowercase hex digits; finishes the hash (call once)

 private:
  void block(const std::uint8_t* p);
  std::uint32_t h_[8];
  std::uint8_t buf_[64];
  std::size_t used_ = 0;
  std::uint64_t total_ = 0;
};

std::string sha256_hex(const std::string& bytes);
// The SHA-256 of a file, read in pieces; throws dgcs::Error naming the path if unreadable.
std::string sha256_file(const std::string& path, std::uint64_t* size = nullptr);

}  // namespace dgcs
