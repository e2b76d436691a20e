// The paper's Table 1 metrics (section 6.3) of a seeder on a dataset's test split
// (docs/factored.md, "The metrics"). Per test instance i (the first K of the split):
//   reference set R_i = the test split's stored solutions of instance i (made by the dataset's
//                       mode-first sequence and the projection: feasible by construction);
//   seeds S_i         = n assignments from the seeder for instance i's tau;
//   error             = mean over S_i of ||phi(x~)||^2 (the paper's phi: inequality rows
//                       max(0, phi), unscaled rows; dgcs::nn::problem_violation_sq);
//   seed precision / coverage     = mean NN distance S_i -> R_i / R_i -> S_i (sample_metrics.h);
//   success rate                  = seeds whose projection ends feasible (options.projector: the
//                                   Ipopt pool, the batched projector or the hybrid, batched.h);
//   solution precision / coverage = the same with the feasible projected solutions in place of S_i;
//   mode coverage                 = |modes(R_i) n modes(feasible solutions)| / |modes(R_i)|, modes
//                                   by TaskSpec::classify_mode (the task's grasp/mode labelling);
//   reference scale               = R_i's own mean NN distance (the scale coverage is judged against).
// The table's values are means over the instances (NaN entries skipped, their count reported).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/dataset/training_split.h"
#include "dgcs/eval/sample_metrics.h"
#include "dgcs/projection/projector.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

// n seeds for one instance into x (n x dim, row-major): (problem, tau of the instance (4 x 64 x 128),
// n, stream) -> x. stream: a number unique to the instance (its index), for the seeder's draws.
using Seeder = std::function<void(const Problem& problem, const float* tau, int n, std::uint64_t stream, std::vector<double>& x)>;

struct EvaluationOptions {
  int test_instances = 30;   // the first K instances of the test split (fewer if it has fewer)
  int samples = 100;         // seeds per instance
  bool project = true;       // false: no success rate, solution metrics or mode coverage (NaN)
  // "ipopt": the Ipopt pool (projection, workers); "batched": the batched projector (batched.h) on
  // max(1, workers) threads, its own iteration limits (projection is not used); "hybrid":
  // batched, then the Ipopt pool on what it leaves. Every result certified by check_violation.
  std::string projector = "ipopt";
  ProjectionOptions projection;
  int workers = -1;          // projection pool (PoolOptions::workers); the batched projector's threads
  eval::DistanceWeights weights;
};

struct InstanceMetrics {
  int instance = 0;
  int references = 0, seeds = 0, feasible = 0;
  double error = 0;                       // mean ||phi(x~)||^2 of the seeds
  double seed_precision = 0, seed_coverage = 0;
  double success_rate = 0;                // feasible / seeds
  double solution_precision = 0, solution_coverage = 0;  // NaN when no seed projected feasible
  int reference_modes = 0, modes_reached = 0;
  double mode_coverage = 0;
  double reference_scale = 0;             // NaN with fewer than two references
};

struct EvaluationTable {
  std::string task;
  std::vector<InstanceMetrics> instances;
  InstanceMetrics mean;                   // means over instances (NaN entries skipped); counts summed
  int solution_metric_instances = 0;      // instances with at least one feasible solution
};

// Throws dgcs::Error when the test split holds no instance with a stored solution, the seeder
// gives the wrong number of values, or a value is not finite (naming the instance).
EvaluationTable evaluate_seeder(const TaskSpec& task, const SplitData& test, const Seeder& seeder, const EvaluationOptions& options);

// The table as text (one row per instance and the mean) and as JSON.
std::string evaluation_table_text(const EvaluationTable& table);
std::string evaluation_table_json(const EvaluationTable& table, const EvaluationOptions& options);

}  // namespace dgcs
