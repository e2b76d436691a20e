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
  int threads() const { return threads_; }

 private:
  int threads_;
};

}  // namespace dgcs::cpu
