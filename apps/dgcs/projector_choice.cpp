#include "projector_choice.h"

#include <chrono>

#include "cli.h"
#include "dgcs/error.h"
#include "dgcs/projection/batched.h"

namespace dgcs::cli {

const std::vector<std::string>& projector_names() {
  static const std::vector<std::string> n = {"ipopt", "batched", "auto"};
  return n;
}

void require_projector(const std::string& name) {
  for (const auto& n : projector_names())
    if (n == name) return;
  throw UsageError{"--projector must be ipopt, batched or auto, got '" + name + "'"};
}

std::vector<ProjectionResult> run_projector(const std::string& name, const Problem& problem,
                                            const std::vector<std::vector<double>>& seeds,
                                            const ProjectionOptions& options, int workers, PoolStats* stats,
                                            std::map<std::string, int>* paths) {
  require_projector(name);
  PoolOptions pool;
  pool.workers = workers;
  std::vector<ProjectionResult> res;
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
  } else {
    HybridOptions h;
    h.batched = b;
    h.ipopt = options;
    h.pool = pool;
    std::vector<ProjectionPath> p;
    res = project_hybrid(problem, seeds, h, &p);
    if (paths)
      for (auto q : p) ++(*paths)[projection_path_name(q)];
    if (stats) stats->workers = workers;
  }
  if (stats) stats->wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace dgcs::cli
