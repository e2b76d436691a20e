// The GPU's Philox uniforms (dgcs::cuda::philox_uniform_fill) equal the CPU's bit for bit.
// Skips, saying why, where dgcs was built without CUDA or no GPU is present.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/device.h"
#include "dgcs/cuda/random.h"
#endif

namespace {

#if defined(DGCS_WITH_CUDA)
#define DGCS_REQUIRE_GPU()                                                                       \
  do {                                                                                           \
    if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here"; \
  } while (0)
#else
#define DGCS_REQUIRE_GPU() GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)"
#endif

// Counts the elements whose bits differ; prints the first few.
size_t count_mismatches(const std::vector<double>& gpu, std::uint64_t seed, std::uint64_t stream) {
  dgcs::PhiloxStream cpu(seed, stream);
  size_t bad = 0;
  for (size_t i = 0; i < gpu.size(); ++i) {
    const double want = cpu.uniform();
    if (std::memcmp(&want, &gpu[i], sizeof want) != 0) {
      if (bad < 5) ADD_FAILURE() << "seed " << seed << " stream " << stream << " element " << i << ": GPU " << gpu[i]
                                 << ", CPU " << want;
      ++bad;
    }
  }
  return bad;
}

TEST(GpuPhilox, UniformsEqualCpuBitForBit) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  // Odd and even lengths, one element, and more than one grid's worth (65535 x 256 x 2).
  const size_t lengths[] = {1, 2, 7, 1000, 4097, 40000001};
  const std::uint64_t keys[][2] = {{0, 0}, {1, 7}, {0x123456789ABCDEF0ull, 0xFFFFFFFF00000001ull}};
  for (size_t n : lengths)
    for (const auto& k : keys) {
      std::vector<double> gpu(n, -1.0);
      dgcs::cuda::philox_uniform_fill(k[0], k[1], gpu.data(), n);
      EXPECT_EQ(count_mismatches(gpu, k[0], k[1]), 0u) << "n = " << n;
    }
#endif
}

TEST(GpuPhilox, EmptyFillTouchesNothingAndNullIsRefused) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  dgcs::cuda::philox_uniform_fill(1, 2, nullptr, 0);  // n = 0: nothing to do, no error
  EXPECT_THROW(dgcs::cuda::philox_uniform_fill(1, 2, nullptr, 3), dgcs::Error);
#endif
}

TEST(GpuDeviceBuffer, MovesOwnershipAndChecksCopySizes) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  dgcs::cuda::DeviceBuffer<double> a(16);
  ASSERT_NE(a.data(), nullptr);
  std::vector<double> in(16), out(16, 0.0);
  for (int i = 0; i < 16; ++i) in[i] = 0.5 * i;
  a.copy_from_host(in.data(), in.size());
  dgcs::cuda::DeviceBuffer<double> b(std::move(a));
  EXPECT_EQ(a.data(), nullptr);
  EXPECT_EQ(a.size(), 0u);
  b.copy_to_host(out.data(), out.size());
  EXPECT_EQ(in, out);
  EXPECT_THROW(b.copy_to_host(out.data(), 17), dgcs::Error);
#endif
}

// These run without a GPU too: the paths a GPU-less machine takes.
TEST(GpuDevice, CountNeverThrowsAndFillWithoutDeviceThrowsDgcsError) {
#if defined(DGCS_WITH_CUDA)
  int n = -1;
  EXPECT_NO_THROW(n = dgcs::cuda::cuda_device_count());
  EXPECT_GE(n, 0);
  if (n == 0) {
    double x[4];
    EXPECT_THROW(dgcs::cuda::philox_uniform_fill(1, 2, x, 4), dgcs::Error);
  }
#else
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#endif
}

TEST(GpuDevice, CudaErrorMessageNamesTheCallFileAndLine) {
#if defined(DGCS_WITH_CUDA)
  try {
    dgcs::cuda::throw_cuda_error(2, "cudaMalloc(&p, bytes)", "some/file.cu", 42);  // 2: cudaErrorMemoryAllocation
    FAIL() << "throw_cuda_error returned";
  } catch (const dgcs::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cudaErrorMemoryAllocation"), std::string::npos) << what;
    EXPECT_NE(what.find("cudaMalloc(&p, bytes)"), std::string::npos) << what;
    EXPECT_NE(what.find("some/file.cu:42"), std::string::npos) << what;
  }
#else
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#endif
}

}  // namespace
