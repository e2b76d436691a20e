#include "projector_choice.h"

#include <chrono>
#include <cstdio>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/projection/batched.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/batched_projector_gpu.h"
#endif

namespace dgcs::cli {

const std::vector<std::string>& projector_names() {
  static const std::vector<std::string> n = {"ipopt", "batched", "gpu", "auto"};
  return n;
}

void require_projector(const std::string& name) {
  for (const auto& n : projector_names())
    if (n == name) return;
  throw UsageError{"--projector must be ipopt, batched, gpu or auto, got '" + name + "'"};
}

bool gpu_projector_usable() {
#if defined(DGCS_WITH_CUDA)
  return cuda::gpu_projector_available();
#else
  return false;
#endif
}

ManyInstanceProjector gpu_dataset_projector(int gpus, int host_threads) {
#if defined(DGCS_WITH_CUDA)
  if (!cuda::gpu_projector_available())
    throw Error("--projector gpu: no CUDA device (or no driver) is present; use batched, hybrid or ipopt");
  BatchedOptions o;
  o.threads = host_threads > 0 ? host_threads : -1;
  return [gpus, o](const std::vector<const Problem*>& problems, const std::vector<int>& instance,
                   const std::vector<std::vector<double>>& seeds) {
    return cuda::project_batched_on_gpus(problems, instance, seeds, o, gpus, cuda::GpuProjectKernel::kThread);
  };
#else
  (void)gpus;
  (void)host_threads;
  throw Error("--projector gpu: this dgcs was built without CUDA; use batched, hybrid or ipopt");
#endif
}

std::vector<ProjectionResult> run_projector(const std::string& name, const Problem& problem,
                                            const std::vector<std::vector<double>>& seeds,
                                            const ProjectionOptions& options, int workers, PoolStats* stats,
                                            std::map<std::string, int>* paths, int stop_after_feasible, int gpus) {
  require_projector(name);
  require_stop_after_fits(stop_after_feasible, name);
  PoolOptions pool;
  pool.workers = workers;
  pool.stop_after_feasible = stop_after_feasible;
  std::vector<ProjectionResult> res;
  const auto any_feasible = [&res] {
    for (const auto& r : res)
      if (r.feasible) return true;
    return false;
  };
  if (name == "ipopt") {
    res = project_all(problem, seeds, options, pool, stats);
    if (paths) (*paths)["ipopt"] += int(res.size());
    return res;
  }
  if (!batched_supports(problem))
    throw Error("--projector " + name + ": the batched projector does not support task \"" + problem.task() + "\"");
  const auto t0 = std::chrono::steady_clock::now();
  BatchedOptions b;
  b.threads = workers > 0 ? workers : 1;
  b.feasibility_tolerance = options.feasibility_tolerance;
  if (stats) *stats = PoolStats{};
  if (name == "batched") {
    res = project_batched(problem, seeds, b);
    if (paths) (*paths)["batched"] += int(res.size());
    if (stats) stats->wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (stats && any_feasible()) stats->first_feasible_ms = stats->wall_ms;
    return res;
  }
  HybridOptions h;
  h.batched = b;
  h.ipopt = options;
  h.pool = pool;
  const bool gpu = name == "gpu" || (name == "auto" && gpu_projector_usable());
  // --stop-after K on the GPU: its warp kernel stops the other problems once K converged
  if (gpu && pool.stop_after_feasible > 0) h.batched.stop_after_converged = b.stop_after_converged = pool.stop_after_feasible;
  // the batched half first, timed on its own: with --stop-after its certified results are the
  // first ones in, and the pool (if it runs) starts after it
  std::vector<ProjectionResult> first;
  if (gpu) {
#if defined(DGCS_WITH_CUDA)
    if (!cuda::gpu_projector_available())
      throw Error("--projector gpu: no CUDA device (or no driver) is present; use batched, ipopt or auto");
    first = gpus > 1 ? cuda::project_batched_on_gpus(problem, seeds, b, gpus) : cuda::project_batched(problem, seeds, b);
#else
    throw Error("--projector gpu: this dgcs was built without CUDA; use batched, ipopt or auto");
#endif
  } else {
    first = project_batched(problem, seeds, b);
  }
  const double batched_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<ProjectionPath> p;
  PoolStats ps;
  res = project_hybrid_from(problem, seeds, std::move(first), h, &p, &ps);
  if (paths)
    for (auto q : p) {
      std::string path = projection_path_name(q);  // "batched", "batched+ipopt", "ipopt", "cancelled"
      if (gpu && path.compare(0, 7, "batched") == 0) path = "gpu" + path.substr(7);
      ++(*paths)[path];
    }
  if (stats) {
    *stats = ps;  // the pool's counts (zero where it did not run)
    stats->workers = workers;
    stats->wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    stats->first_feasible_ms = ps.first_feasible_ms >= 0 ? batched_ms + ps.first_feasible_ms : -1;
  }
  return res;
}

void require_stop_after_fits(long long stop_after_feasible, const std::string& projector) {
  if (stop_after_feasible < 0 || stop_after_feasible > (1ll << 30))
    throw UsageError{"--stop-after must be in 1 .. 2^30 (feasible results), got " + std::to_string(stop_after_feasible)};
  if (stop_after_feasible > 0 && projector == "batched")
    throw UsageError{"--stop-after goes with --projector ipopt, gpu or auto (the batched projector gives every result at once)"};
}

int parse_stop_after(const std::optional<std::string>& value, const std::string& projector) {
  if (!value) return 0;
  const long long k = parse_int(*value, "--stop-after");
  if (k < 1) throw UsageError{"--stop-after must be in 1 .. 2^30 (feasible results), got " + *value};
  require_stop_after_fits(k, projector);
  return int(k);
}

std::string first_feasible_line(double first_feasible_ms, const char* from, int stop_after, int cancelled) {
  char buf[128];
  if (first_feasible_ms >= 0) std::snprintf(buf, sizeof buf, "first feasible result after %.1f ms (from %s)", first_feasible_ms, from);
  else std::snprintf(buf, sizeof buf, "first feasible result: none");
  std::string s = buf;
  if (stop_after && first_feasible_ms >= 0 && cancelled)
    s += "; stopped after " + std::to_string(stop_after) + " feasible, " + std::to_string(cancelled) + " seed(s) cancelled";
  else if (stop_after)
    s += "; --stop-after " + std::to_string(stop_after) + " not reached";
  return s;
}

}  // namespace dgcs::cli
