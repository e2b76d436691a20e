// The backend's random draws on the device, from the CPU's own Philox code (dgcs/math/philox.h,
// host+device): normal i and uniform i of a stream are computed directly from their Philox block,
// so thread i draws element i and the numbers equal the CPU's bit for bit. The stream number may
// follow an iteration counter in device memory (DrawStream::iteration), read by the kernels, so a
// captured step draws anew at every replay.
#include "dgcs/math/philox.h"
#include "nn_internal.cuh"

namespace dgcs::cuda {
namespace {

__device__ std::uint64_t stream_at(std::uint64_t base, const std::int64_t* iteration, int k) {
  return base + (iteration ? std::uint64_t(*iteration) * 256u : 0u) + std::uint64_t(k);
}

__global__ void normal_kernel(std::uint64_t seed, std::uint64_t base, const std::int64_t* iteration /* 1 or null */, int k,
                              std::int64_t first, std::int64_t n, float* out /* n */) {
  const std::uint64_t stream = stream_at(base, iteration, k);
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    out[i] = float(philox_normal_at(seed, stream, std::uint64_t(first + i)));
}

__global__ void uniform_kernel(std::uint64_t seed, std::uint64_t base, const std::int64_t* iteration, int k, std::int64_t first,
                               std::int64_t n, float* out /* n */) {
  const std::uint64_t stream = stream_at(base, iteration, k);
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    out[i] = float(philox_uniform_at(seed, stream, std::uint64_t(first + i)));
}

// One thread: PhiloxStream(seed, s).below(n) in order (rejection makes draw b depend on the ones
// before it), as the CPU does. Batches are small (<= a few thousand rows).
// The first `first` picks are drawn and dropped (a data-parallel replica's slice of the batch).
__global__ void pick_rows_kernel(std::uint64_t seed, std::uint64_t base, const std::int64_t* iteration, int k, std::int64_t first,
                                 int batch, std::uint32_t n, const int* data_instance /* n */, int* rows /* batch */,
                                 int* instance /* batch */) {
  PhiloxStream pick(seed, stream_at(base, iteration, k));
  for (std::int64_t b = 0; b < first; ++b) (void)pick.below(n);
  for (int b = 0; b < batch; ++b) {
    const int i = int(pick.below(n));
    rows[b] = i;
    instance[b] = data_instance[i];
  }
}

// x[b] = data_x[rows[b]] (row_dim values), grid-stride over batch x row_dim.
__global__ void gather_kernel(const float* src /* n x dim */, const int* index /* batch */, int batch, std::int64_t dim,
                              float* dst /* batch x dim */) {
  const std::int64_t total = std::int64_t(batch) * dim;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t b = t / dim, j = t - b * dim;
    dst[t] = src[std::int64_t(index[b]) * dim + j];
  }
}

// float4 variant where dim is a multiple of 4 (tau: 32768 values a row).
__global__ void gather4_kernel(const float4* src, const int* index, int batch, std::int64_t dim4, float4* dst) {
  const std::int64_t total = std::int64_t(batch) * dim4;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t b = t / dim4, j = t - b * dim4;
    dst[t] = src[std::int64_t(index[b]) * dim4 + j];
  }
}

__global__ void advance_kernel(std::int64_t* counter) { counter[0] += 1; }

constexpr unsigned kMaxGrid = 65535u * 8u;
unsigned capped_grid(std::int64_t n) { return std::min<unsigned>(grid_for(n), kMaxGrid); }

void gather(cudaStream_t s, const float* src, const int* index, int batch, std::int64_t dim, float* dst) {
  if (batch <= 0 || dim <= 0) return;
  const bool aligned = dim % 4 == 0 && (reinterpret_cast<std::uintptr_t>(src) % 16 == 0) && (reinterpret_cast<std::uintptr_t>(dst) % 16 == 0);
  if (aligned) {
    gather4_kernel<<<capped_grid(batch * (dim / 4)), kThreads, 0, s>>>(reinterpret_cast<const float4*>(src), index, batch, dim / 4,
                                                                        reinterpret_cast<float4*>(dst));
  } else {
    gather_kernel<<<capped_grid(batch * dim), kThreads, 0, s>>>(src, index, batch, dim, dst);
  }
  DGCS_CUDA_LAUNCH_CHECK("gather");
}

}  // namespace

void CudaNnBackend::draw_normal(std::uint64_t seed, dnn::DrawStream ds, int k, std::int64_t first, std::int64_t n, float* out, Stream st) {
  if (n <= 0) return;
  DGCS_CHECK(out != nullptr && first >= 0, "CudaNnBackend::draw_normal: out is null or first < 0");
  normal_kernel<<<capped_grid(n), kThreads, 0, impl_->resolve(st)>>>(seed, ds.base, ds.iteration, k, first, n, out);
  DGCS_CUDA_LAUNCH_CHECK("normal_kernel");
}

void CudaNnBackend::draw_uniform(std::uint64_t seed, dnn::DrawStream ds, int k, std::int64_t first, std::int64_t n, float* out,
                                 Stream st) {
  if (n <= 0) return;
  DGCS_CHECK(out != nullptr && first >= 0, "CudaNnBackend::draw_uniform: out is null or first < 0");
  uniform_kernel<<<capped_grid(n), kThreads, 0, impl_->resolve(st)>>>(seed, ds.base, ds.iteration, k, first, n, out);
  DGCS_CUDA_LAUNCH_CHECK("uniform_kernel");
}

void CudaNnBackend::draw_rows(const dnn::DeviceDataset& data, std::uint64_t seed, dnn::DrawStream ds, int k, std::int64_t first,
                              int batch, int* rows, int* instance, float* x, float* tau, Stream st) {
  DGCS_CHECK(data.n >= 1 && data.n <= 0xffffffffll, "CudaNnBackend::draw_rows: the dataset has no rows (or too many)");
  DGCS_CHECK(batch >= 0 && first >= 0, "CudaNnBackend::draw_rows: batch < 0 or first < 0");
  if (batch == 0) return;
  const cudaStream_t s = impl_->resolve(st);
  if (!rows || !instance) {
    const std::size_t need = std::size_t(2) * std::size_t(batch);
    if (impl_->row_scratch.size() < need) {
      DGCS_CHECK(!stream_capturing(s), "CudaNnBackend::draw_rows: its scratch would have to grow during capture; pass rows and instance "
                                       "or run once uncaptured first");
      impl_->row_scratch = DeviceBuffer<int>();
      impl_->row_scratch = DeviceBuffer<int>(need);
    }
    if (!rows) rows = impl_->row_scratch.data();
    if (!instance) instance = impl_->row_scratch.data() + batch;
  }
  pick_rows_kernel<<<1, 1, 0, s>>>(seed, ds.base, ds.iteration, k, first, batch, std::uint32_t(data.n), data.instance.data(), rows, instance);
  DGCS_CUDA_LAUNCH_CHECK("pick_rows_kernel");
  if (x) gather(s, data.rows.data(), rows, batch, data.row_dim, x);
  if (tau) gather(s, data.tau.data(), instance, batch, data.tau_numel, tau);
}

void CudaNnBackend::advance(std::int64_t* counter, Stream st) {
  advance_kernel<<<1, 1, 0, impl_->resolve(st)>>>(counter);
  DGCS_CUDA_LAUNCH_CHECK("advance_kernel");
}

}  // namespace dgcs::cuda
