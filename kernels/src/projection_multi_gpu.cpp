// project_batched_on_gpus / project_hybrid_on_gpus (dgcs/cuda/batched_projector_gpu.h): the GPU
// projector over several GPUs of this process, a host thread per GPU.
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/cuda/device.h"

namespace dgcs::cuda {

namespace {

void check_gpus(int gpus) {
  const int present = cuda_device_count();
  DGCS_CHECK(gpus >= 1 && gpus <= present,
             "project_batched_on_gpus: " + std::to_string(gpus) + " GPU(s) asked for, " + std::to_string(present) + " present");
}

// Seeds [0, n) in `gpus` contiguous slices, slice [a, b) projected by run(a, b, per) on device r
// (a host thread each; per: the options with the host's certification threads shared out); the
// results in the order of the seeds, each with the whole call's wall time per seed.
template <class RunSlice>
std::vector<ProjectionResult> over_gpus(std::size_t n, const BatchedOptions& options, int gpus, const RunSlice& run) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<ProjectionResult>> parts(static_cast<std::size_t>(gpus));
  BatchedOptions per = options;
  const int host_threads = options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  per.threads = std::max(1, host_threads / gpus);
  on_devices(gpus, [&](int r) {
    const std::size_t a = n * std::size_t(r) / std::size_t(gpus), b = n * std::size_t(r + 1) / std::size_t(gpus);
    if (a < b) parts[std::size_t(r)] = run(std::ptrdiff_t(a), std::ptrdiff_t(b), per);
  });
  std::vector<ProjectionResult> out;
  out.reserve(n);
  for (auto& p : parts)
    for (auto& r : p) out.push_back(std::move(r));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (ProjectionResult& r : out) r.wall_ms = n ? ms / double(n) : 0;  // one call served them all
  return out;
}

}  // namespace

std::vector<ProjectionResult> project_batched_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus) {
  check_gpus(gpus);
  if (gpus == 1) return cuda::project_batched(problem, seeds, options, nullptr);
  return over_gpus(seeds.size(), options, gpus, [&](std::ptrdiff_t a, std::ptrdiff_t b, const BatchedOptions& per) {
    return cuda::project_batched(problem, {seeds.begin() + a, seeds.begin() + b}, per, nullptr);
  });
}

std::vector<ProjectionResult> project_batched_on_gpus(const std::vector<const Problem*>& problems,
                                                      const std::vector<int>& instance,
                                                      const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus, GpuProjectKernel kernel) {
  check_gpus(gpus);
  DGCS_CHECK(kernel != GpuProjectKernel::kAuto, "project_batched_on_gpus: name the kernel (auto may differ per slice)");
  DGCS_CHECK(instance.size() == seeds.size(), "project_batched_on_gpus: " + std::to_string(instance.size()) +
                                                  " instance indices for " + std::to_string(seeds.size()) + " seeds");
  return over_gpus(seeds.size(), options, gpus, [&](std::ptrdiff_t a, std::ptrdiff_t b, const BatchedOptions& per) {
    return cuda::project_batched(problems, {instance.begin() + a, instance.begin() + b},
                                 {seeds.begin() + a, seeds.begin() + b}, per, nullptr, nullptr, kernel);
  });
}

std::vector<ProjectionResult> project_hybrid_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                     const HybridOptions& options, int gpus, std::vector<ProjectionPath>* paths) {
  DGCS_CHECK(options.warm_start_violation >= 0, "hybrid option warm_start_violation must be >= 0");
  return project_hybrid_from(problem, seeds, project_batched_on_gpus(problem, seeds, options.batched, gpus), options, paths);
}

}  // namespace dgcs::cuda
