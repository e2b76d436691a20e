// philox_uniform_at(seed, stream, i) is the i-th uniform() of PhiloxStream(seed, stream): the
// direct form that GPU threads use must agree bit for bit with the sequential stream.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "dgcs/math/philox.h"

namespace {

std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

TEST(PhiloxUniformAt, EqualsTheStreamsSequence) {
  const std::uint64_t seeds[] = {0, 1, 0xFFFFFFFFull, 0x123456789ABCDEF0ull, ~0ull};
  const std::uint64_t streams[] = {0, 7, 0x100000000ull, ~0ull};
  for (std::uint64_t seed : seeds)
    for (std::uint64_t stream : streams) {
      dgcs::PhiloxStream s(seed, stream);
      for (std::uint64_t i = 0; i < 1001; ++i)
        ASSERT_EQ(bits(s.uniform()), bits(dgcs::philox_uniform_at(seed, stream, i)))
            << "seed " << seed << " stream " << stream << " i " << i;
    }
}

TEST(PhiloxUniformAt, InUnitIntervalAndDistinctAcrossStreamsAndSeeds) {
  double sum = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = dgcs::philox_uniform_at(42, 3, std::uint64_t(i));
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);  // mean of U(0,1); its standard error here is 0.002
  EXPECT_NE(bits(dgcs::philox_uniform_at(42, 3, 0)), bits(dgcs::philox_uniform_at(42, 4, 0)));
  EXPECT_NE(bits(dgcs::philox_uniform_at(42, 3, 0)), bits(dgcs::philox_uniform_at(43, 3, 0)));
}

// Philox4x32-10 known-answer vectors (Random123's kat_vectors): the generator itself is right.
TEST(Philox4x32, KnownAnswers) {
  const dgcs::Philox4x32 zero = dgcs::philox4x32_10({{0, 0, 0, 0}}, 0, 0);
  EXPECT_EQ(zero.v[0], 0x6627e8d5u);
  EXPECT_EQ(zero.v[1], 0xe169c58du);
  EXPECT_EQ(zero.v[2], 0xbc57ac4cu);
  EXPECT_EQ(zero.v[3], 0x9b00dbd8u);
  const dgcs::Philox4x32 ones = dgcs::philox4x32_10({{~0u, ~0u, ~0u, ~0u}}, ~0u, ~0u);
  EXPECT_EQ(ones.v[0], 0x408f276du);
  EXPECT_EQ(ones.v[1], 0x41c83b0eu);
  EXPECT_EQ(ones.v[2], 0xa20bc7c6u);
  EXPECT_EQ(ones.v[3], 0x6d5451fdu);
  const dgcs::Philox4x32 pi = dgcs::philox4x32_10({{0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u}}, 0xa4093822u, 0x299f31d0u);
  EXPECT_EQ(pi.v[0], 0xd16cfe09u);
  EXPECT_EQ(pi.v[1], 0x94fdccebu);
  EXPECT_EQ(pi.v[2], 0x5001e420u);
  EXPECT_EQ(pi.v[3], 0x24126ea1u);
}

}  // namespace
