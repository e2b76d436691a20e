// The batched projector on the CPU (batched_projector.h's template over threads), its
// certification, and the hybrid projector: batched first, the Ipopt pool for what it leaves.
//
// Every result is certified by the same independent check as Ipopt's: check_violation(problem,
// x) in double, feasible iff max_violation <= feasibility_tolerance (1e-6); the iteration's own
// convergence test decides nothing. Status codes (ProjectionResult::status): kStatusBatched*.
#pragma once

#include <string>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"

namespace dgcs {

// batched::Status as ProjectionResult::status (ipopt_status_name knows them).
constexpr int kStatusBatchedConverged = -2000;
constexpr int kStatusBatchedStalled = -2001;
constexpr int kStatusBatchedMaxIter = -2002;
constexpr int kStatusBatchedNonFinite = -2003;
constexpr int kStatusBatchedLayoutMismatch = -2004;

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
};

void validate(const BatchedOptions& options);  // throws dgcs::Error naming the bad field

// Whether the batched projector knows the problem's task (pick-place, handover, assembly).
bool batched_supports(const Problem& problem);

// Results in the order of seeds, each certified (feasible, max_violation from check_violation).
// Throws dgcs::Error for an unsupported problem (naming its task), bad options, or a seed of the
// wrong size (naming its index).
std::vector<ProjectionResult> project_batched(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options = {});

// Which path a sample took in project_hybrid.
enum class ProjectionPath {
  kBatched,       // certified by the batched projector
  kBatchedIpopt,  // batched left it near-feasible (max_violation <= warm_start_violation):
                  // Ipopt from the batched x (its objective: the distance to that x)
  kIpopt          // batched left it far: Ipopt from the seed
};
const char* projection_path_name(ProjectionPath p);  // "batched", "batched+ipopt", "ipopt"

struct HybridOptions {
  BatchedOptions batched;
  ProjectionOptions ipopt;
  PoolOptions pool;
  double warm_start_violation = 1e-2;
};

// Batched on every seed, then the Ipopt pool on every uncertified one (paths above).
std::vector<ProjectionResult> project_hybrid(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                             const HybridOptions& options, std::vector<ProjectionPath>* paths = nullptr);

}  // namespace dgcs
