// The batched projector on the GPU (batched_projector_gpu.h): the method of batched::project_one
// (core/projection/include/dgcs/projection/batched_projector.h) with one warp per problem
// (projection_warp.cuh), instantiated for pick-place, handover and assembly in float and double:
// the kernels and the driver run<Eval> in projection_run.cuh, one translation unit per task
// (projection_batched_<task>.cu); this file has the per-device state and the public API.
//
// The kernel runs what the CPU driver (core/projection/src/batched.cpp, solve_range) runs per
// seed, batched::project_seed, as warp::project_seed: the same Settings (batched_settings), the
// same float -> double polish hand-over, the same statuses; the host certifies every result with
// the CPU's certify_batched_result.
//
// Two kernels (GpuProjectKernel): a warp per problem, or a thread per problem running
// batched::project_seed itself (for batches larger than the device holds as warps).
// Memory of the warp kernel: per problem (one block of W warps), warp::shared_bytes(n) of shared memory (the
// packed system matrix and two n-vectors: 16.6 KB for handover's n = 62); in global memory, one
// slice per problem: warp::work_reals(n, m_max, nnz_max, K) doubles (the float pass reuses them
// as floats), warp::work_ints(n, nnz_max, blocks_max, variables, pair_items) ints, m_max flags, and 2 n doubles (polish
// seed, x) + 2 n floats (seed, x). The lanes of a warp read a problem's vectors at consecutive
// addresses. The device buffers are cached between calls (grow only), so a call of 1000 seeds
// does no cudaMalloc after the first.
#include "projection_run.cuh"

namespace dgcs::cuda {

namespace projection_detail {

int current_device() {
  int dev = 0;
  DGCS_CUDA_CHECK(cudaGetDevice(&dev));
  DGCS_CHECK(dev >= 0 && dev < kMaxDevices, "gpu batched projector: device " + std::to_string(dev) + " (at most " +
                                                std::to_string(kMaxDevices) + " devices)");
  return dev;
}

// The SMs of the current device (1 if it cannot be asked).
int sm_count() {
  static std::array<std::atomic<int>, kMaxDevices> cache{};  // 0: not asked yet
  const int dev = current_device();
  int sms = cache[size_t(dev)].load();
  if (sms > 0) return sms;
  int count = 0;
  if (cudaDeviceGetAttribute(&count, cudaDevAttrMultiProcessorCount, dev) != cudaSuccess) count = 1;
  sms = std::max(1, count);
  cache[size_t(dev)].store(sms);
  return sms;
}

// A problem's latency is one thread's: spread the problems over every SM (1000 on 132 SMs: 8
// threads a block, not 16 blocks of 64 on 16 SMs), so each has its SM's L1 mostly to itself.
int threads_per_thread_block(int batch) {
  return std::max(1, std::min(kThreadBlockMax, (batch + sm_count() - 1) / sm_count()));
}

Arena& arena() {
  static std::array<Arena, kMaxDevices> a;
  return a[size_t(current_device())];
}

}  // namespace projection_detail

using projection_detail::run;

bool gpu_projector_available() { return cuda_device_count() > 0; }

std::vector<ProjectionResult> project_batched(const std::vector<const Problem*>& problems, const std::vector<int>& instance,
                                              const std::vector<std::vector<double>>& seeds, const BatchedOptions& options,
                                              cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel) {
  validate(options);
  DGCS_CHECK(!problems.empty(), "gpu batched projector: no problems");
  DGCS_CHECK(instance.size() == seeds.size(), "gpu batched projector: " + std::to_string(instance.size()) +
                                                  " instance indices for " + std::to_string(seeds.size()) + " seeds");
  for (size_t k = 0; k < problems.size(); ++k) DGCS_CHECK(problems[k], "gpu batched projector: problem " + std::to_string(k) + " is null");
  for (size_t i = 0; i < seeds.size(); ++i) {
    DGCS_CHECK(instance[i] >= 0 && instance[i] < int(problems.size()),
               "gpu batched projector: seed " + std::to_string(i) + " names instance " + std::to_string(instance[i]) +
                   " of " + std::to_string(problems.size()));
    const int n = problems[size_t(instance[i])]->num_variables();
    DGCS_CHECK(int(seeds[i].size()) == n, "batched projector: seed " + std::to_string(i) + " has " +
                                              std::to_string(seeds[i].size()) + " values, the problem " + std::to_string(n));
  }
  std::vector<ProjectionResult> out;
  if (times) {
    const bool phases = times->phases;
    *times = GpuProjectTimes{};
    times->phases = phases;
  }
  const bool known = with_task(*problems[0], [&](const auto& p0) {
    using TP = std::decay_t<decltype(p0)>;
    std::vector<const TP*> P;
    for (size_t k = 0; k < problems.size(); ++k) {
      const auto* p = dynamic_cast<const TP*>(problems[k]);
      if (!p) throw Error("gpu batched projector: problem " + std::to_string(k) + " (" + problems[k]->task() +
                          ") is not of the first problem's task (" + problems[0]->task() + ")");
      P.push_back(p);
    }
    if (seeds.empty()) return;
    out = run<typename TP::Task>(P, instance, seeds, options, stream, times, kernel);
  });
  if (!known)
    throw Error("batched projector: task \"" + problems[0]->task() + "\" is not supported (pick-place, handover, assembly)");
  return out;
}

std::vector<ProjectionResult> project_batched(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options, cudaStream_t stream, GpuProjectTimes* times,
                                              GpuProjectKernel kernel) {
  return project_batched(std::vector<const Problem*>{&problem}, std::vector<int>(seeds.size(), 0), seeds, options, stream,
                         times, kernel);
}

std::vector<ProjectionResult> project_hybrid(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                             const HybridOptions& options, std::vector<ProjectionPath>* paths,
                                             cudaStream_t stream) {
  DGCS_CHECK(options.warm_start_violation >= 0, "hybrid option warm_start_violation must be >= 0");
  return project_hybrid_from(problem, seeds, project_batched(problem, seeds, options.batched, stream), options, paths);
}

}  // namespace dgcs::cuda
