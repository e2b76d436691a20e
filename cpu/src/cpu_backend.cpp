#include "dgcs/cpu/cpu_backend.h"

#include <algorithm>
#include <thread>
#include <vector>

#include "dgcs/error.h"

namespace dgcs::cpu {

CpuBackend::CpuBackend(int threads)
    : threads_(threads > 0 ? threads : std::max(1, int(std::thread::hardware_concurrency()))) {}

namespace {
template <class T>
void run(const Problem& P, const T* X, int batch, T* F, T* J, int threads) {
  DGCS_CHECK(batch >= 0, "batch must be >= 0");
  DGCS_CHECK(batch == 0 || (X && F), "X and F must not be null");
  const size_t n = P.num_variables(), m = P.num_constraints(), nnz = P.jacobian_nnz();
  auto work = [&](int begin, int end) {
    for (int b = begin; b < end; ++b) P.evaluate(X + b * n, F + b * m, J ? J + b * nnz : nullptr);
  };
  const int t = std::min(threads, std::max(1, batch / 16));
  if (t <= 1) return work(0, batch);
  std::vector<std::thread> pool;
  for (int i = 0; i < t; ++i) pool.emplace_back(work, int(int64_t(batch) * i / t), int(int64_t(batch) * (i + 1) / t));
  for (auto& th : pool) th.join();
}
}  // namespace

void CpuBackend::evaluate_batch(const Problem& P, const float* X, int batch, float* F, float* J) const {
  run(P, X, batch, F, J, threads_);
}
void CpuBackend::evaluate_batch(const Problem& P, const double* X, int batch, double* F, double* J) const {
  run(P, X, batch, F, J, threads_);
}

}  // namespace dgcs::cpu
