// Uniform numbers on the GPU with the CPU's own Philox code (dgcs/math/philox.h, host+device).
#include <cuda_runtime.h>

#include <algorithm>

#include "dgcs/cuda/device.h"
#include "dgcs/cuda/random.h"
#include "dgcs/error.h"
#include "dgcs/math/philox.h"

namespace dgcs::cuda {
namespace {

constexpr int kThreads = 256;
constexpr unsigned kMaxBlocks = 65535;  // a grid-stride loop covers the rest

// One Philox block (4 words) per iteration gives uniforms 2j and 2j+1: as philox_uniform_at,
// without computing each block twice.
__global__ void philox_uniform_kernel(std::uint64_t seed, std::uint64_t stream,
                                      double* out,      // n
                                      std::uint64_t n) {
  const std::uint32_t k0 = std::uint32_t(seed), k1 = std::uint32_t(seed >> 32);
  const std::uint64_t n_blocks = (n + 1) / 2;
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n_blocks;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    const Philox4x32 b = philox4x32_10(philox_counter(j, stream), k0, k1);
    out[2 * j] = philox_u01(b.v[0], b.v[1]);
    if (2 * j + 1 < n) out[2 * j + 1] = philox_u01(b.v[2], b.v[3]);
  }
}

}  // namespace

void philox_uniform_fill(std::uint64_t seed, std::uint64_t stream, double* out_host, std::size_t n) {
  if (n == 0) return;
  DGCS_CHECK(out_host != nullptr, "philox_uniform_fill: out_host is null");
  DeviceBuffer<double> out(n);
  const std::uint64_t n_blocks = (std::uint64_t(n) + 1) / 2;
  const unsigned grid = unsigned(std::min<std::uint64_t>((n_blocks + kThreads - 1) / kThreads, kMaxBlocks));
  philox_uniform_kernel<<<grid, kThreads>>>(seed, stream, out.data(), n);
  DGCS_CUDA_CHECK(cudaGetLastError());
  out.copy_to_host(out_host, n);  // cudaMemcpy waits for the kernel and reports its errors
}

}  // namespace dgcs::cuda
