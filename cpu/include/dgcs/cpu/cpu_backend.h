// The reference backend: Problem::evaluate per sample, the batch split over threads.
#pragma once

#include "dgcs/backend.h"

namespace dgcs::cpu {

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(int threads = 0);  // 0: all hardware threads
  std::string name() const override { return "cpu"; }
  bool supports(const Problem&) const override { return true; }
  void evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const override;
  // The same in double precision (the projection's).
  void evaluate_batch(const Problem& problem, const double* X, int batch, double* F, double* J) const;
  // The analytic term (backend.h): per row in double (x converted from float, the problem's
  // double evaluate, sq and grad accumulated in double in the order of
  // dgcs::nn::problem_violation_sq: rows in order for sq, Jacobian values in order for grad),
  // then rounded to float. The rows are split over the backend's threads; each row's result
  // does not depend on the split (same bits for any number of threads).
  std::unique_ptr<ProblemBatch> prepare(const std::vector<const Problem*>& problems) const override;
  std::unique_ptr<ProblemBatch> prepare(const std::vector<const Problem*>& problems,
                                        const BatchOptions& options) const override;
  int threads() const { return threads_; }

 private:
  int threads_;
};

// One row of the CPU analytic term in double: sq = sum_r (s_r phi_r)^2 and, when grad is not
// null, grad = 2 J^T S^2 phi (n values), phi the paper's (inequality rows max(0, phi)).
// scale: per row (num_constraints values; nullptr: all 1). What CpuBackend's ProblemBatch runs.
double violation_sq_row(const Problem& problem, const double* scale, const double* x, double* grad);

}  // namespace dgcs::cpu
