// Projection of a seed x~ onto the constraint manifold (paper, Algorithm 1 and eq. (2)):
//
//     min_x ||x - x~||^2   s.t.  phi_eq(x) = 0,  phi_ineq(x) <= 0,  lower <= x <= upper
//
// solved by Ipopt (Debian's 3.11.9; by default with our thread-safe block LDL^T, linear_solver "dense") with the problem's exact sparse Jacobian.
// Hessian: the constraints' second derivatives are not implemented, so the exact Hessian of the
// Lagrangian is not available. Two choices (ProjectionOptions::hessian):
//   kLimitedMemory  Ipopt's L-BFGS approximation of the Lagrangian's Hessian (default);
//   kFiniteDifference  the Lagrangian's Hessian with the constraints' curvature from forward
//                   differences of the exact gradient J^T lambda (n extra Jacobian evaluations
//                   an iteration): Newton's method without second derivatives in code;
//   kObjectiveOnly  the objective's exact Hessian 2 I, the constraints' curvature ignored
//                   (a Gauss-Newton-like step; cheaper per iteration, may need more of them).
// bench/bench_projection measures both; docs/solve-format.md records the numbers and the choice.
//
// Feasibility is decided ONLY by an independent re-evaluation of phi at the returned x
// (check_violation(problem, x).max_violation() <= options.feasibility_tolerance), never by
// Ipopt's status; the status and the iteration count are kept for every solve.
//
// Periodic yaws: the yaw of a "base_se2" variable (its third value) is an angle; a seed whose
// yaw lies outside that variable's bounds is shifted by the multiple of 2 pi that puts it
// nearest the bounds' middle before the solve (Rand Data seeds come from instances whose base
// boxes differ: B's yaw pi and -pi are one heading). The objective and `objective` then measure
// from the shifted seed. wrap_seed_yaws does it (exposed for tests).
//
// Failures never throw out of project(): an exception in the evaluation, a NaN/Inf value (the
// callback returns false and Ipopt reports it), a time budget exceeded — each becomes a result
// with feasible = false and a message in `error`.
//
// Thread safety: Debian's Ipopt 3.11.9 + MUMPS 5.5 crashes when two solves run at once in one
// process (docs: ../shared/DESIGN.md, "Facts measured"). Run at most one Projector per process at
// a time; pool.h runs many in parallel as worker processes. (linear_solver "dense" itself keeps no
// global state and is reentrant; Ipopt's getrusage timers still serialize threads.)
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "dgcs/problem/problem.h"

namespace dgcs {

enum class HessianMode { kLimitedMemory, kObjectiveOnly, kFiniteDifference };

struct ProjectionOptions {
  double tol = 1e-8;                 // Ipopt `tol`: the (scaled) NLP error for convergence
  double constr_viol_tol = 1e-7;     // Ipopt `constr_viol_tol`: absolute constraint violation
  // Ipopt `max_iter`. 150: on 4 scenes x 24 Rand seeds as many feasible as 300 (74/96) for 26 %
  // less CPU (100: 71/96, 44 % less; docs/solve-format.md).
  int max_iter = 150;
  // Time budget of one solve [ms]. Enforced twice: Ipopt's `max_cpu_time` (CPU seconds) and a
  // wall-clock check after every iteration (the solve stops with User_Requested_Stop and
  // error "time budget exceeded"). <= 0: no budget.
  double time_budget_ms = 1000;
  // "dense": our block LDL^T with Bunch-Kaufman core (libdgcs_hsl.so, loaded through Ipopt's
  // run-time HSL loader from the folder of libdgcs_projection.so, dense_solver_library_path();
  // Ipopt then runs with linear_solver ma27); thread-safe. Anything else is passed to Ipopt's
  // `linear_solver` as is ("mumps"). A failed load throws dgcs::Error naming the path.
  std::string linear_solver = "dense";
  // Ipopt `mumps_mem_percent` (Ipopt's default 1000): MUMPS's extra workspace. 5 cuts MUMPS's
  // per-solve set-up (DESIGN: 5 -> 3.4 ms on a toy); Ipopt enlarges it by itself when short.
  int mumps_mem_percent = 5;
  std::string mu_strategy = "adaptive";  // Ipopt `mu_strategy`
  int print_level = 0;                   // Ipopt `print_level` (0: silent)
  HessianMode hessian = HessianMode::kLimitedMemory;
  // Ipopt `limited_memory_max_history` (kLimitedMemory). 2, not Ipopt's 6: every stored pair costs two more
  // linear solves per iteration; 2 was 20-33 % cheaper at equal or better success (docs/solve-format.md).
  int limited_memory_max_history = 2;
  // The independent check: feasible iff check_violation(...).max_violation() <= this.
  double feasibility_tolerance = kFeasibilityTolerance;
  // Early stop of hopeless solves (Ipopt's intermediate callback): with b(k) the smallest primal
  // infeasibility inf_pr of iterations 0..k, the solve stops at iteration k >= stall_iterations
  // when b(k) > stall_factor * b(k - stall_iterations) and the current inf_pr > stall_min_infeasibility:
  // the infeasibility has not shrunk by the factor over the last stall_iterations iterations and
  // is still far from feasible. The result then has status User_Requested_Stop and error
  // "stopped early: ...". 0: never. The defaults (80, 0.99, 0.1): the only rule of those tried
  // that lost (almost) nothing on 2 x 960 Rand solves of every task and preset: 1 of 1098
  // feasible solutions lost, 2.4 % of the iterations saved; faster rules lose more
  // (docs/solve-format.md, "Early stop"; bench/bench_pool_waste.cpp). Ipopt's inf_pr plateaus
  // for tens of iterations before many late successes, so it is a weak predictor.
  int stall_iterations = 80;
  double stall_factor = 0.99;
  double stall_min_infeasibility = 0.1;
  // Keep inf_pr of every intermediate callback (one per iteration, a few more around a
  // restoration phase; the rule's k counts these) in ProjectionResult::infeasibility.
  bool record_infeasibility = false;
};

// Ipopt's ApplicationReturnStatus codes, as ints (IpReturnCodes_inc.h) — kept here so that
// users need no Ipopt header. Codes of our own, never returned by Ipopt:
constexpr int kStatusNotRun = -1000;         // the solve never started (e.g. bad seed size)
constexpr int kStatusWorkerCrashed = -1001;  // pool: the worker process died on this seed
constexpr int kStatusWatchdogKilled = -1002; // pool: the worker ran far past its budget, killed
constexpr int kStatusCancelled = -1003;      // pool: not finished when PoolOptions::stop_after_feasible was met

// "Solve_Succeeded", "Infeasible_Problem_Detected", ... ("Unknown(17)" for an unknown code).
std::string ipopt_status_name(int status);

struct ProjectionResult {
  std::vector<double> x;           // the solution (the last iterate on failure; the seed if none)
  bool feasible = false;           // the independent check, see above
  int status = kStatusNotRun;      // Ipopt's ApplicationReturnStatus (or kStatus* above)
  int iterations = 0;              // Ipopt's iteration count
  double wall_ms = 0;              // wall time of the solve
  double max_violation = 0;        // check_violation(problem, x).max_violation() (inf if NaN)
  double objective = 0;            // ||x - x~||^2 at x
  std::string error;               // empty unless something went wrong (exception, NaN, budget, early stop)
  bool stopped_early = false;      // the stall rule stopped it (ProjectionOptions::stall_iterations)
  std::vector<double> infeasibility;  // inf_pr per iteration (ProjectionOptions::record_infeasibility)
  std::string status_name() const { return ipopt_status_name(status); }
};

// wrap_seed_yaws (dgcs/problem/problem.h) shifts such yaws; the projection applies it to every seed.

// Holds one IpoptApplication with the options set, reused for every solve (a solve builds its
// algorithm afresh, so a result does not depend on earlier solves). Not thread-safe.
class Projector {
 public:
  explicit Projector(const ProjectionOptions& options = {});
  ~Projector();
  Projector(const Projector&) = delete;
  Projector& operator=(const Projector&) = delete;

  const ProjectionOptions& options() const { return options_; }
  // Never throws for a failed solve; a seed of the wrong size gives status kStatusNotRun.
  ProjectionResult project(const Problem& problem, const std::vector<double>& seed);

 private:
  struct Impl;
  ProjectionOptions options_;
  std::unique_ptr<Impl> impl_;
};

// One solve with a fresh Projector.
ProjectionResult project(const Problem& problem, const std::vector<double>& seed, const ProjectionOptions& options = {});

// The absolute path of libdgcs_hsl.so (next to libdgcs_projection.so), used by linear_solver "dense".
std::string dense_solver_library_path();

// Validates options (positive tolerances, max_iter >= 0, known hessian / solver names are left
// to Ipopt): throws dgcs::Error naming the bad field.
void validate(const ProjectionOptions& options);

}  // namespace dgcs
