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

std::vector<ProjectionResult> project_batched_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus) {
  const int present = cuda_device_count();
  DGCS_CHECK(gpus >= 1 && gpus <= present,
             "project_batched_on_gpus: " + std::to_string(gpus) + " GPU(s) asked for, " + std::to_string(present) + " present");
  if (gpus == 1) return cuda::project_batched(problem, seeds, options, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = seeds.size();
  std::vector<std::vector<ProjectionResult>> parts(static_cast<std::size_t>(gpus));
  BatchedOptions per = options;
  const int host_threads = options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  per.threads = std::max(1, host_threads / gpus);  // the certification's threads, shared out
  on_devices(gpus, [&](int r) {
    const std::size_t a = n * std::size_t(r) / std::size_t(gpus), b = n * std::size_t(r + 1) / std::size_t(gpus);
    if (a == b) return;
    const std::vector<std::vector<double>> slice(seeds.begin() + std::ptrdiff_t(a), seeds.begin() + std::ptrdiff_t(b));
    parts[std::size_t(r)] = cuda::project_batched(problem, slice, per, nullptr);
  });
  std::vector<ProjectionResult> out;
  out.reserve(n);
  for (auto& p : parts)
    for (auto& r : p) out.push_back(std::move(r));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (ProjectionResult& r : out) r.wall_ms = n ? ms / double(n) : 0;  // one call served them all
  return out;
}

std::vector<ProjectionResult> project_batched_on_gpus(const std::vector<const Problem*>& problems,
                                                      const std::vector<int>& instance,
                                                      const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus, GpuProjectKernel kernel) {
  const int present = cuda_device_count();
  DGCS_CHECK(gpus >= 1 && gpus <= present,
             "project_batched_on_gpus: " + std::to_string(gpus) + " GPU(s) asked for, " + std::to_string(present) + " present");
  DGCS_CHECK(kernel != GpuProjectKernel::kAuto, "project_batched_on_gpus: name the kernel (auto may differ per slice)");
  DGCS_CHECK(instance.size() == seeds.size(), "project_batched_on_gpus: " + std::to_string(instance.size()) +
                                                  " instance indices for " + std::to_string(seeds.size()) + " seeds");
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = seeds.size();
  std::vector<std::vector<ProjectionResult>> parts(static_cast<std::size_t>(gpus));
  BatchedOptions per = options;
  const int host_threads = options.threads > 0 ? options.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  per.threads = std::max(1, host_threads / gpus);  // the certification's threads, shared out
  on_devices(gpus, [&](int r) {
    const std::size_t a = n * std::size_t(r) / std::size_t(gpus), b = n * std::size_t(r + 1) / std::size_t(gpus);
    if (a == b) return;
    const std::vector<std::vector<double>> slice(seeds.begin() + std::ptrdiff_t(a), seeds.begin() + std::ptrdiff_t(b));
    const std::vector<int> inst(instance.begin() + std::ptrdiff_t(a), instance.begin() + std::ptrdiff_t(b));
    parts[std::size_t(r)] = cuda::project_batched(problems, inst, slice, per, nullptr, nullptr, kernel);
  });
  std::vector<ProjectionResult> out;
  out.reserve(n);
  for (auto& p : parts)
    for (auto& r : p) out.push_back(std::move(r));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (ProjectionResult& r : out) r.wall_ms = n ? ms / double(n) : 0;  // one call served them all
  return out;
}

std::vector<ProjectionResult> project_hybrid_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                     const HybridOptions& options, int gpus, std::vector<ProjectionPath>* paths) {
  DGCS_CHECK(options.warm_start_violation >= 0, "hybrid option warm_start_violation must be >= 0");
  return project_hybrid_from(problem, seeds, project_batched_on_gpus(problem, seeds, options.batched, gpus), options, paths);
}

}  // namespace dgcs::cuda
