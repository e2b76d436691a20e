// Projections on threads of one process (pool.h: project_all_threads), one Projector (Ipopt)
// per thread. Needs a thread-safe linear solver: only linear_solver "dense" (our reentrant
// LDL^T) is accepted; MUMPS crashes when two solves share a process (DESIGN).
#include <atomic>
#include <thread>

#include "dgcs/error.h"
#include "dgcs/projection/pool.h"

namespace dgcs {

std::vector<ProjectionResult> project_all_threads(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                  const ProjectionOptions& options, int threads) {
  validate(options);
  if (options.linear_solver != "dense")
    throw Error("project_all_threads: linear_solver '" + options.linear_solver +
                "' is not thread-safe here; only \"dense\" may run on several threads");
  if (threads <= 0) threads = online_cpus();
  threads = std::max(1, std::min<int>(threads, int(seeds.size())));
  std::vector<ProjectionResult> results(seeds.size());
  std::atomic<size_t> next{0};
  auto work = [&]() {
    Projector projector(options);
    for (size_t i = next++; i < seeds.size(); i = next++) results[i] = projector.project(problem, seeds[i]);
  };
  if (threads == 1) {
    work();
    return results;
  }
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  for (auto& th : pool) th.join();
  return results;
}

}  // namespace dgcs
