// Random numbers on the GPU from the same Philox generator as the CPU (dgcs/math/philox.h):
// the same (seed, stream) gives bit-identical numbers on both.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dgcs::cuda {

// out_host[i] = the i-th uniform() of PhiloxStream(seed, stream), i < n, drawn on the current
// CUDA device (dgcs::philox_uniform_at(seed, stream, i)). out_host: n doubles in host memory.
// Synchronous. Throws dgcs::Error when there is no usable device or a CUDA call fails.
void philox_uniform_fill(std::uint64_t seed, std::uint64_t stream, double* out_host, std::size_t n);

}  // namespace dgcs::cuda
