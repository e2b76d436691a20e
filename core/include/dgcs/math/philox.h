// Philox4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC'11):
// a counter-based generator, so the CPU and GPU draw the same numbers for the same
// (seed, counter). Integer arithmetic only: identical on every machine.
#pragma once

#include <cstdint>

#include "dgcs/math/se3.h"  // DGCS_HD

namespace dgcs {

struct Philox4x32 {
  std::uint32_t v[4];
};

DGCS_HD Philox4x32 philox4x32_10(Philox4x32 ctr, std::uint32_t k0, std::uint32_t k1) {
  const std::uint32_t M0 = 0xD2511F53u, M1 = 0xCD9E8D57u, W0 = 0x9E3779B9u, W1 = 0xBB67AE85u;
  for (int round = 0; round < 10; ++round) {
    const std::uint64_t p0 = std::uint64_t(M0) * ctr.v[0];
    const std::uint64_t p1 = std::uint64_t(M1) * ctr.v[2];
    const std::uint32_t hi0 = std::uint32_t(p0 >> 32), lo0 = std::uint32_t(p0);
    const std::uint32_t hi1 = std::uint32_t(p1 >> 32), lo1 = std::uint32_t(p1);
    ctr = {{hi1 ^ ctr.v[1] ^ k0, lo1, hi0 ^ ctr.v[3] ^ k1, lo0}};
    k0 += W0;
    k1 += W1;
  }
  return ctr;
}

// The counter of block `block` of stream `stream`: {block_lo, block_hi, stream_lo, stream_hi}.
DGCS_HD Philox4x32 philox_counter(std::uint64_t block, std::uint64_t stream) {
  return {{std::uint32_t(block), std::uint32_t(block >> 32), std::uint32_t(stream), std::uint32_t(stream >> 32)}};
}

// A double in [0, 1) with 53 random bits from two 32-bit draws, `first` drawn before `second`.
DGCS_HD double philox_u01(std::uint32_t first, std::uint32_t second) {
  const std::uint64_t hi = first >> 5, lo = second >> 6;  // 27 + 26 bits
  return double(hi * 67108864ull + lo) * (1.0 / 9007199254740992.0);
}

// A stream of uniform numbers for one (seed, stream) pair: block i of the stream is
// philox(counter = philox_counter(i, stream), key = seed).
class PhiloxStream {
 public:
  DGCS_HD PhiloxStream(std::uint64_t seed, std::uint64_t stream)
      : k0_(std::uint32_t(seed)), k1_(std::uint32_t(seed >> 32)), stream_(stream) {}

  DGCS_HD std::uint32_t next_u32() {
    if (used_ == 4) {
      buf_ = philox4x32_10(philox_counter(block_, stream_), k0_, k1_);
      ++block_;
      used_ = 0;
    }
    return buf_.v[used_++];
  }
  // Uniform in [0, 1) with 53 random bits.
  DGCS_HD double uniform() {
    const std::uint32_t first = next_u32();
    const std::uint32_t second = next_u32();
    return philox_u01(first, second);
  }
  DGCS_HD double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), n > 0 (rejection, no modulo bias).
  DGCS_HD std::uint32_t below(std::uint32_t n) {
    const std::uint32_t limit = std::uint32_t(0x100000000ull - (0x100000000ull % n));
    std::uint32_t r;
    do r = next_u32(); while (limit != 0 && r >= limit);
    return r % n;
  }
  // Standard normal (Box-Muller).
  DGCS_HD double normal() {
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  std::uint32_t k0_, k1_;
  std::uint64_t stream_;
  std::uint64_t block_ = 0;
  Philox4x32 buf_{{0, 0, 0, 0}};
  int used_ = 4;
};

// The index-th uniform() of a fresh PhiloxStream(seed, stream) that draws nothing else, computed
// directly (one Philox block, no state): uniform i takes words 2i and 2i+1 of the stream, that is
// words 2 (i mod 2) and 2 (i mod 2) + 1 of block i / 2. This lets GPU thread i draw element i.
DGCS_HD double philox_uniform_at(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const Philox4x32 b = philox4x32_10(philox_counter(index >> 1, stream), std::uint32_t(seed), std::uint32_t(seed >> 32));
  const int w = int(index & 1) * 2;
  return philox_u01(b.v[w], b.v[w + 1]);
}

// The index-th normal() of a fresh PhiloxStream(seed, stream) that draws nothing else: normal i
// takes uniforms 2i and 2i + 1, that is the four words of block i (u1 from words 0, 1; u2 from
// words 2, 3), so GPU thread i can draw normal i.
DGCS_HD double philox_normal_at(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const Philox4x32 b = philox4x32_10(philox_counter(index, stream), std::uint32_t(seed), std::uint32_t(seed >> 32));
  double u1 = philox_u01(b.v[0], b.v[1]);
  if (u1 < 1e-300) u1 = 1e-300;
  const double u2 = philox_u01(b.v[2], b.v[3]);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace dgcs
