// The batched projector on the CPU (batched_projector.h's template over threads), its
// certification, and the hybrid projector: batched first, the Ipopt pool for what it leaves.
//
// Every result is certified by the same independent check as Ipopt's: check_violation(problem,
// x) in double, feasible iff max_violation <= feasibility_tolerance (1e-6); the iteration's own
// convergence test decides nothing. Status codes (ProjectionResult::status): kStatusBatched*.
#pragma once

#include <string>
#include <type_traits>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/batched_projector.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"

namespace dgcs {

// batched::Status as ProjectionResult::status (ipopt_status_name knows them).
constexpr int kStatusBatchedConverged = -2000;
constexpr int kStatusBatchedStalled = -2001;
constexpr int kStatusBatchedMaxIter = -2002;
constexpr int kStatusBatchedNonFinite = -2003;
constexpr int kStatusBatchedLayoutMismatch = -2004;
constexpr int kStatusBatchedCancelled = -2005;  // stopped by stop_after_converged (x: its iterate then)

struct BatchedOptions {
  int threads = 1;            // CPU threads (< 0: one per online CPU)
  int max_iter = 100;         // accepted steps
  // "double": the whole iteration in double. "float": float until it converges to float_tol
  // (or stops), then a double polish from there (max_iter steps more): the GPU's plan.
  std::string precision = "double";
  double tol = 1e-9;          // the double iteration's convergence tolerance
  double float_tol = 1e-4;    // the float iteration's
  double seed_pull = 1;       // batched::Settings (batched_projector.h; chosen in docs/solve-format.md)
  double seed_pull_decay = 0.1;
  int stall_iterations = 15;
  double stall_factor = 0.5;
  double stall_floor = 1e-3;
  // The independent check, as ProjectionOptions::feasibility_tolerance.
  double feasibility_tolerance = kFeasibilityTolerance;
  // The GPU's warp kernel only (a user who wants the first K solutions fast): once K problems of
  // the call converged, every other problem stops at its next iteration (Batched_Cancelled, x its
  // iterate); what ran to the end is the same bits as without the rule. 0: off. The CPU driver and
  // the GPU's thread kernel run every problem to its end.
  int stop_after_converged = 0;
  // The GPU's warp kernel only: the warps that work on one problem (1, 2, 4 or 8: a thread block
  // of that many warps, the evaluation's blocks dealt to them, the linear algebra over all their
  // threads; projection_warp.cuh); 0: auto, the most of 8, 4, 2 with which the whole batch is
  // still on the device at once (16 seeds: 8; 1000 seeds on a 132-SM card: 2), else 1. It
  // changes the results by rounding only (nvcc contracts the group kernels' evaluation
  // differently): set it to keep a seed's bits independent of the batch size.
  int gpu_warps_per_problem = 0;
};

void validate(const BatchedOptions& options);  // throws dgcs::Error naming the bad field

// The iteration's settings in precision T from the options, as the CPU and the GPU drivers run
// it: float stops at float_tol (mu_min and ineq_target 1e-6: float's resolution), double at
// tol; polish (the double pass after the float one) has no pull to the seed.
template <class T>
batched::Settings<T> batched_settings(const BatchedOptions& o, bool polish) {
  batched::Settings<T> s;
  s.max_iter = o.max_iter;
  s.tol = T(std::is_same<T, float>::value ? o.float_tol : o.tol);
  s.seed_pull = T(polish ? 0.0 : o.seed_pull);
  s.seed_pull_decay = T(o.seed_pull_decay);
  s.stall_iterations = o.stall_iterations;
  s.stall_factor = T(o.stall_factor);
  s.stall_floor = T(o.stall_floor);
  if (std::is_same<T, float>::value) {
    s.mu_min = T(1e-6);
    s.ineq_target = T(1e-6);
  }
  return s;
}

// Whether the batched projector knows the problem's task (pick-place, handover, assembly).
bool batched_supports(const Problem& problem);

// Results in the order of seeds, each certified (feasible, max_violation from check_violation).
// Throws dgcs::Error for an unsupported problem (naming its task), bad options, or a seed of the
// wrong size (naming its index).
std::vector<ProjectionResult> project_batched(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options = {});

// The certified result of one batched projection, as project_batched makes it (and the GPU's
// dgcs::cuda::project_batched, kernels/include/dgcs/cuda/batched_projector_gpu.h): x the
// iterate, batched_status a batched::Status, the objective ||x - seed||^2, max_violation from
// check_violation(problem, x) in double (inf if NaN or if it threw, with `error` saying so),
// feasible iff max_violation <= feasibility_tolerance. wall_ms is left 0 for the caller.
ProjectionResult certify_batched_result(const Problem& problem, const std::vector<double>& seed, std::vector<double> x,
                                        int batched_status, int iterations, double feasibility_tolerance);

// Which path a sample took in project_hybrid.
enum class ProjectionPath {
  kBatched,       // certified by the batched projector
  kBatchedIpopt,  // batched left it near-feasible (max_violation <= warm_start_violation):
                  // Ipopt from the batched x (its objective: the distance to that x)
  kIpopt,         // batched left it far: Ipopt from the seed
  kCancelled      // pool.stop_after_feasible was met before Ipopt finished it (or, when the batched
                  // projector certified enough, before Ipopt ran): kStatusCancelled, x = the seed
};
const char* projection_path_name(ProjectionPath p);  // "batched", "batched+ipopt", "ipopt", "cancelled"

struct HybridOptions {
  BatchedOptions batched;
  ProjectionOptions ipopt;
  PoolOptions pool;
  double warm_start_violation = 1e-2;
};

// Batched on every seed, then the Ipopt pool on every uncertified one (paths above). stats: the
// pool's (crashed or watchdog-killed solves, workers; all zero when every seed was certified by
// the batched projector and the pool did not run). options.pool.stop_after_feasible K > 0 (a user
// who wants the first K solutions fast): when the batched projector certified C >= K, the pool
// does not run and every uncertified seed is cancelled (kStatusCancelled, x = the seed, path
// kCancelled, counted in stats->cancelled); else the pool runs with K - C and cancels as it does.
std::vector<ProjectionResult> project_hybrid(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                             const HybridOptions& options, std::vector<ProjectionPath>* paths = nullptr,
                                             PoolStats* stats = nullptr);

// The hybrid's second half: `first` the certified batched results of `seeds` (from the CPU's
// project_batched or the GPU's), the Ipopt pool on every uncertified one. options.batched is
// not used. stats->first_feasible_ms counts from this call's start, when the batched results are
// in: 0 when they hold a certified one, else the pool's (a caller adds the batched half's time).
// Throws dgcs::Error when first and seeds differ in size.
std::vector<ProjectionResult> project_hybrid_from(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                  std::vector<ProjectionResult> first, const HybridOptions& options,
                                                  std::vector<ProjectionPath>* paths = nullptr, PoolStats* stats = nullptr);

// The CPU projectors by name, as `dgcs dataset generate` and `dgcs evaluate` take them: "ipopt"
// (the Ipopt pool, project_all), "batched" (project_batched on max(1, pool.workers) threads, all
// CPUs when pool.workers < 0; `options` not used) or "hybrid" (project_hybrid with both). Every
// result is certified by check_violation. stats: the Ipopt pool's (zero for "batched").
// require_cpu_projector throws dgcs::Error naming an unknown name; project_with does too.
void require_cpu_projector(const std::string& name);
std::vector<ProjectionResult> project_with(const std::string& projector, const Problem& problem,
                                           const std::vector<std::vector<double>>& seeds, const ProjectionOptions& options,
                                           const PoolOptions& pool, PoolStats* stats = nullptr);

}  // namespace dgcs
