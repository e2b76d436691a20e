// The batched projector on CPU threads (batched.h).
#include "dgcs/projection/batched.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "dgcs/error.h"
#include "dgcs/problem/assembly_eval.h"
#include "dgcs/problem/handover_eval.h"
#include "dgcs/problem/pick_place_eval.h"
#include "dgcs/problem/task_problem.h"
#include "dgcs/problem/with_task.h"
#include "dgcs/projection/batched_projector.h"

namespace dgcs {

namespace {

using Clock = std::chrono::steady_clock;

int to_status(int s) {
  switch (s) {
    case batched::kConverged: return kStatusBatchedConverged;
    case batched::kStalled: return kStatusBatchedStalled;
    case batched::kMaxIter: return kStatusBatchedMaxIter;
    case batched::kNonFinite: return kStatusBatchedNonFinite;
    case batched::kCancelled: return kStatusBatchedCancelled;
    default: return kStatusBatchedLayoutMismatch;
  }
}

// One problem's layout and work space in precision T, built once per thread.
template <class T>
struct Prepared {
  std::vector<unsigned char> row_ineq;
  std::vector<T> lower, upper, reals, x, seed;
  std::vector<int> ints;
  std::vector<unsigned char> flags;
  batched::Layout<T> layout;
  Prepared(const Problem& p, int K) : row_ineq(size_t(p.num_constraints()), 0) {
    for (const auto& b : p.blocks())
      for (int r = 0; r < b.rows; ++r) row_ineq[size_t(b.row + r)] = b.type == ConstraintType::kInequality;
    lower.assign(p.lower().begin(), p.lower().end());
    upper.assign(p.upper().begin(), p.upper().end());
    const int n = p.num_variables(), m = p.num_constraints(), nnz = p.jacobian_nnz(), nb = int(p.blocks().size());
    reals.resize(size_t(batched::work_reals(n, m, nnz, K)));
    ints.resize(size_t(batched::work_ints(n, nb)));
    flags.resize(size_t(m));
    x.resize(size_t(n));
    seed.resize(size_t(n));
    layout = {n, m, nnz, nb, row_ineq.data(), lower.data(), upper.data()};
  }
  batched::Work<T> work() { return {reals.data(), ints.data(), flags.data()}; }
};

template <class Eval>
void solve_range(const TaskProblem<Eval>& P, const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                 std::atomic<size_t>& next, std::vector<ProjectionResult>& out) {
  Prepared<double> D(P, o.stall_iterations);
  Prepared<float> F(P, o.stall_iterations);
  const auto sd = batched_settings<double>(o, false), sp = batched_settings<double>(o, true);
  const auto sf = batched_settings<float>(o, false);
  const bool use_float = o.precision == "float";
  for (size_t i; (i = next.fetch_add(1)) < seeds.size();) {
    const auto t0 = Clock::now();
    const std::vector<double>& seed = seeds[i];
    ProjectionResult& r = out[i];
    int it = 0;
    const int st = batched::project_seed<Eval>(P.params_float(), P.params(), F.layout, D.layout, seed.data(), use_float,
                                               sf, sd, sp, F.work(), D.work(), F.seed.data(), F.x.data(),
                                               D.seed.data(), D.x.data(), &it);
    r = certify_batched_result(P, seed, D.x, st, it, o.feasibility_tolerance);
    r.wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
}

}  // namespace

ProjectionResult certify_batched_result(const Problem& problem, const std::vector<double>& seed, std::vector<double> x,
                                        int st, int iterations, double feasibility_tolerance) {
  ProjectionResult r;
  r.x = std::move(x);
  r.status = to_status(st);
  r.iterations = iterations;
  const size_t n = std::min(r.x.size(), seed.size());
  double obj = 0;
  for (size_t k = 0; k < n; ++k) obj += (r.x[k] - seed[k]) * (r.x[k] - seed[k]);
  r.objective = obj;
  try {
    DGCS_CHECK(int(r.x.size()) == problem.num_variables(), "batched result: x has " + std::to_string(r.x.size()) +
                                                                " values, the problem " + std::to_string(problem.num_variables()));
    r.max_violation = check_violation(problem, r.x.data()).max_violation();
  } catch (const std::exception& e) {
    r.max_violation = std::numeric_limits<double>::infinity();
    r.error = std::string("violation check threw: ") + e.what();
  }
  if (!std::isfinite(r.max_violation)) r.max_violation = std::numeric_limits<double>::infinity();
  r.feasible = r.max_violation <= feasibility_tolerance;
  if (st == batched::kLayoutMismatch) r.error = "batched projector: the task emitted other blocks than the problem's layout";
  return r;
}

void validate(const BatchedOptions& o) {
  DGCS_CHECK(o.max_iter >= 0, "batched option max_iter must be >= 0");
  DGCS_CHECK(o.precision == "double" || o.precision == "float",
             "batched option precision must be \"double\" or \"float\", got \"" + o.precision + "\"");
  DGCS_CHECK(o.tol > 0 && std::isfinite(o.tol), "batched option tol must be > 0");
  DGCS_CHECK(o.float_tol > 0 && std::isfinite(o.float_tol), "batched option float_tol must be > 0");
  DGCS_CHECK(o.seed_pull >= 0 && std::isfinite(o.seed_pull), "batched option seed_pull must be >= 0");
  DGCS_CHECK(o.seed_pull_decay >= 0 && o.seed_pull_decay <= 1, "batched option seed_pull_decay must be in [0, 1]");
  DGCS_CHECK(o.stall_iterations >= 0, "batched option stall_iterations must be >= 0 (0: no stall test)");
  DGCS_CHECK(o.stall_factor > 0 && o.stall_factor <= 1, "batched option stall_factor must be in (0, 1]");
  DGCS_CHECK(o.stall_floor >= 0, "batched option stall_floor must be >= 0");
  DGCS_CHECK(o.feasibility_tolerance >= 0 && std::isfinite(o.feasibility_tolerance),
             "batched option feasibility_tolerance must be >= 0");
  DGCS_CHECK(o.stop_after_converged >= 0, "batched option stop_after_converged must be >= 0 (0: off)");
  DGCS_CHECK(o.gpu_warps_per_problem == 0 || o.gpu_warps_per_problem == 1 || o.gpu_warps_per_problem == 2 ||
                 o.gpu_warps_per_problem == 4 || o.gpu_warps_per_problem == 8,
             "batched option gpu_warps_per_problem must be 0 (auto), 1, 2, 4 or 8, not " +
                 std::to_string(o.gpu_warps_per_problem));
}

bool batched_supports(const Problem& problem) {
  return with_task(problem, [](const auto&) {});
}

std::vector<ProjectionResult> project_batched(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options) {
  validate(options);
  const int n = problem.num_variables();
  for (size_t i = 0; i < seeds.size(); ++i)
    DGCS_CHECK(int(seeds[i].size()) == n, "batched projector: seed " + std::to_string(i) + " has " +
                                              std::to_string(seeds[i].size()) + " values, the problem " + std::to_string(n));
  std::vector<ProjectionResult> out(seeds.size());
  const int threads = std::max(1, std::min<int>(options.threads < 0 ? online_cpus() : options.threads,
                                                int(std::max<size_t>(1, seeds.size()))));
  const bool known = with_task(problem, [&](const auto& P) {
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back([&] { solve_range(P, seeds, options, next, out); });
    solve_range(P, seeds, options, next, out);
    for (auto& th : pool) th.join();
  });
  if (!known) throw Error("batched projector: task \"" + problem.task() + "\" is not supported (pick-place, handover, assembly)");
  return out;
}

const char* projection_path_name(ProjectionPath p) {
  switch (p) {
    case ProjectionPath::kBatched: return "batched";
    case ProjectionPath::kBatchedIpopt: return "batched+ipopt";
    case ProjectionPath::kCancelled: return "cancelled";
    default: return "ipopt";
  }
}

std::vector<ProjectionResult> project_hybrid(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                             const HybridOptions& options, std::vector<ProjectionPath>* paths, PoolStats* stats) {
  DGCS_CHECK(options.warm_start_violation >= 0, "hybrid option warm_start_violation must be >= 0");
  return project_hybrid_from(problem, seeds, project_batched(problem, seeds, options.batched), options, paths, stats);
}

std::vector<ProjectionResult> project_hybrid_from(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                  std::vector<ProjectionResult> first, const HybridOptions& options,
                                                  std::vector<ProjectionPath>* paths, PoolStats* stats) {
  if (stats) *stats = PoolStats{};
  DGCS_CHECK(options.warm_start_violation >= 0, "hybrid option warm_start_violation must be >= 0");
  DGCS_CHECK(first.size() == seeds.size(), "project_hybrid_from: " + std::to_string(first.size()) +
                                               " batched results for " + std::to_string(seeds.size()) + " seeds");
  DGCS_CHECK(options.pool.stop_after_feasible >= 0, "hybrid pool option stop_after_feasible must be >= 0");
  std::vector<ProjectionResult> out = std::move(first);
  std::vector<ProjectionPath> path(seeds.size(), ProjectionPath::kBatched);
  int certified = 0;
  for (const auto& r : out) certified += r.feasible ? 1 : 0;
  const int stop_after = options.pool.stop_after_feasible;
  if (stats && certified > 0) stats->first_feasible_ms = 0;  // the batched results were in at the start
  if (stop_after > 0 && certified >= stop_after) {
    // enough certified by the batched projector: Ipopt does not run; the rest is cancelled as the pool cancels
    for (size_t i = 0; i < out.size(); ++i) {
      if (out[i].feasible) continue;
      out[i] = cancelled_result(seeds[i], stop_after, out[i].wall_ms);
      path[i] = ProjectionPath::kCancelled;
      if (stats) ++stats->cancelled;
    }
    if (paths) *paths = std::move(path);
    return out;
  }
  std::vector<std::vector<double>> again;
  std::vector<size_t> which;
  for (size_t i = 0; i < out.size(); ++i) {
    if (out[i].feasible) continue;
    const bool warm = out[i].max_violation <= options.warm_start_violation;
    path[i] = warm ? ProjectionPath::kBatchedIpopt : ProjectionPath::kIpopt;
    again.push_back(warm ? out[i].x : seeds[i]);
    which.push_back(i);
  }
  if (!again.empty()) {
    PoolOptions pool = options.pool;  // the feasible results still missing (0: all of them)
    if (stop_after > 0) pool.stop_after_feasible = stop_after - certified;
    const auto res = project_all(problem, again, options.ipopt, pool, stats);
    if (stats && certified > 0) stats->first_feasible_ms = 0;  // the pool's own start counts after the batched results
    for (size_t k = 0; k < which.size(); ++k) {
      ProjectionResult r = res[k];
      if (r.status == kStatusCancelled) path[which[k]] = ProjectionPath::kCancelled;
      r.wall_ms += out[which[k]].wall_ms;
      r.iterations += out[which[k]].iterations;
      double obj = 0;  // the distance to the original seed, whatever Ipopt started from
      for (size_t j = 0; j < r.x.size(); ++j) obj += (r.x[j] - seeds[which[k]][j]) * (r.x[j] - seeds[which[k]][j]);
      r.objective = obj;
      out[which[k]] = std::move(r);
    }
  }
  if (paths) *paths = std::move(path);
  return out;
}

void require_cpu_projector(const std::string& name) {
  if (name != "ipopt" && name != "batched" && name != "hybrid")
    throw Error("unknown projector '" + name + "' (ipopt, batched or hybrid)");
}

std::vector<ProjectionResult> project_with(const std::string& projector, const Problem& problem,
                                           const std::vector<std::vector<double>>& seeds, const ProjectionOptions& options,
                                           const PoolOptions& pool, PoolStats* stats) {
  require_cpu_projector(projector);
  if (projector == "ipopt") return project_all(problem, seeds, options, pool, stats);
  BatchedOptions batched;
  batched.threads = pool.workers < 0 ? -1 : std::max(1, pool.workers);
  if (projector == "batched") {
    if (stats) *stats = PoolStats{};
    return project_batched(problem, seeds, batched);
  }
  return project_hybrid(problem, seeds, HybridOptions{batched, options, pool}, nullptr, stats);
}

}  // namespace dgcs
