// The CUDA ProblemBatch (the analytic term of eq. (6) on the device) against the CPU
// ProblemBatch on fresh random rows of every task, scaled and with unit scales. Skips, saying
// why, without CUDA or a GPU.
//
// Tolerance: the GPU evaluates the task's template in float32 and accumulates sq and
// 2 J^T S^2 phi in float; the CPU in double, rounded once at the end. x is the same float
// input on both sides, so the difference is float32 rounding through the templates (forward
// kinematics chains of ~100 operations, eps = 6e-8: ~1e-6 relative on a row of size ~1, the
// F parity test of test_gpu_pick_place.cpp measures the float side within 1e-5 (1 + |F|)) and in
// the sums over ~100 rows. Hence per row: |sq_gpu - sq_cpu| <= 2e-4 sq_cpu + 1e-7 and
// ||g_gpu - g_cpu||_2 <= 2e-3 ||g_cpu||_2 + 1e-5: 100x that rounding. Piecewise rows (the
// nearest sphere, pair or corner, the grasp axis) may switch between float and double where two
// candidates are within rounding of each other; such a row's gradient (rarely its value) jumps.
// Mode seeds sit on such ties by construction, so the allowance is measured, not guessed: the
// CPU at x moved by one ulp in every number, judged by the same bounds, gives the rows that
// switch under rounding alone (u); the GPU may exceed the bounds in 3 u + 1 % of the rows
// (gradient) and 3 u + 0.5 % (value). Each is reported.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/scenes/task.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#endif

using namespace dgcs;

TEST(GpuProblemBatch, MatchesCpuProblemBatchOnRandomRowsOfEveryTask) {
#if !defined(DGCS_WITH_CUDA)
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#else
  if (cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here";
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    SCOPED_TRACE(task);
    const TaskSpec& spec = task_spec(task);
    std::vector<std::unique_ptr<Problem>> problems;
    std::vector<const Problem*> ptrs;
    for (std::uint64_t s = 1; s <= 6; ++s) {
      problems.push_back(spec.make_problem(spec.sample_scene(s)));
      ptrs.push_back(problems.back().get());
    }
    const int n = ptrs[0]->num_variables(), batch = 6000;
    PhiloxStream rng(2027, 1);
    std::vector<float> x(static_cast<size_t>(batch) * n);
    std::vector<int> instance(static_cast<size_t>(batch));
    for (int b = 0; b < batch; ++b) {
      instance[size_t(b)] = int(rng.below(std::uint32_t(ptrs.size())));
      const Problem& P = *ptrs[size_t(instance[size_t(b)])];
      std::vector<double> xr;
      if (b % 4 == 0) {
        const auto modes = spec.modes(P);
        xr = spec.mode_seed(P, modes[rng.below(std::uint32_t(modes.size()))], rng);
      } else {
        xr = spec.reference_point(P);
        const double spread = b % 4 == 1 ? 0.02 : (b % 4 == 2 ? 0.2 : 1.0);
        for (int k = 0; k < n; ++k) xr[size_t(k)] += spread * rng.uniform(-1, 1);
      }
      for (int k = 0; k < n; ++k) x[size_t(b) * n + k] = float(xr[size_t(k)]);
    }
    cuda::DeviceBuffer<float> d_x(x.size()), d_sq(static_cast<size_t>(batch)), d_g(x.size());
    cuda::DeviceBuffer<int> d_inst(instance.size());
    d_x.copy_from_host(x.data(), x.size());
    d_inst.copy_from_host(instance.data(), instance.size());
    std::vector<float> sq_c0, sq_g0;  // variant 0's sq: the bound rows' share of variant 2 is the difference
    for (int variant = 0; variant < 3; ++variant) {  // scaled, unit scales, scaled with the bound rows
      const bool unit = variant == 1;
      SCOPED_TRACE(variant == 0 ? "scaled" : variant == 1 ? "unit scales" : "scaled, bound rows");
      BatchOptions opt;
      opt.unit_scales = unit;
      if (variant == 2) opt.bound_weights.assign(ptrs[0]->variables().size(), 1.0);
      const auto cpu = cpu::CpuBackend().prepare(ptrs, opt);
      const auto gpu = cuda::CudaBackend().prepare(ptrs, opt);
      EXPECT_EQ(gpu->scaled(), !unit);
      EXPECT_EQ(gpu->num_variables(), n);
      std::vector<float> sq_c(static_cast<size_t>(batch)), g_c(x.size()), sq_g(static_cast<size_t>(batch)), g_g(x.size()), sq_v(static_cast<size_t>(batch));
      cpu->violation_sq(x.data(), instance.data(), batch, sq_c.data(), g_c.data(), nullptr);
      gpu->violation_sq(d_x.data(), d_inst.data(), batch, d_sq.data(), d_g.data(), nullptr);
      d_sq.copy_to_host(sq_g.data(), sq_g.size());
      d_g.copy_to_host(g_g.data(), g_g.size());
      if (variant == 0) sq_c0 = sq_c, sq_g0 = sq_g;
      // the host's own sensitivity: the CPU at x moved by one ulp in every number, judged by the
      // same bounds (rows where a piecewise row switches under rounding alone)
      std::vector<float> xu(x), sq_u(sq_c.size()), g_u(g_c.size());
      for (float& v : xu) v = std::nextafter(v, 1e30f);
      cpu->violation_sq(xu.data(), instance.data(), batch, sq_u.data(), g_u.data(), nullptr);
      int ulp_sq = 0, ulp_g = 0;
      auto grad_off = [&](const std::vector<float>& ga, int b) {
        double dn = 0, cn = 0;
        for (int k = 0; k < n; ++k) {
          const double d = double(ga[size_t(b) * n + k]) - g_c[size_t(b) * n + k];
          dn += d * d;
          cn += double(g_c[size_t(b) * n + k]) * g_c[size_t(b) * n + k];
        }
        return std::sqrt(dn) / (2e-3 * std::sqrt(cn) + 1e-5);
      };
      for (int b = 0; b < batch; ++b) {
        ulp_sq += std::abs(double(sq_u[size_t(b)]) - sq_c[size_t(b)]) / (2e-4 * sq_c[size_t(b)] + 1e-7) > 1;
        ulp_g += grad_off(g_u, b) > 1;
      }
      int bad_sq = 0, bad_g = 0, nonfinite = 0;
      double worst_sq = 0, worst_g = 0;
      for (int b = 0; b < batch; ++b) {
        const double c = sq_c[size_t(b)], g = sq_g[size_t(b)];
        if (!std::isfinite(g)) {
          if (nonfinite++ < 3)
            ADD_FAILURE() << "row " << b << " (instance " << instance[size_t(b)] << "): gpu sq " << g << ", cpu " << c
                          << " (NaN: the device emitted other blocks than the layout, or phi was not finite)";
          continue;
        }
        const double e = std::abs(g - c) / (2e-4 * c + 1e-7);
        worst_sq = std::max(worst_sq, e);
        if (e > 1 && bad_sq++ < 5) {
          std::cerr << "  sq row " << b << ": gpu " << g << " cpu " << c;
          if (variant == 2)
            std::cerr << " (bound rows: gpu " << g - sq_g0[size_t(b)] << " cpu " << c - sq_c0[size_t(b)] << ")";
          std::cerr << "\n";
        }
        const double eg = grad_off(g_g, b);
        worst_g = std::max(worst_g, eg);
        if (eg > 1 && bad_g++ < 5) std::cerr << "  grad row " << b << ": " << eg << " x the bound\n";
      }
      std::cerr << "  " << task << (unit ? " unit" : variant == 2 ? " scaled+bounds" : " scaled") << ": sq outside the bound in " << bad_sq << " of " << batch
                << " rows, grad in " << bad_g << " (worst ratio to the bound: sq " << worst_sq << ", grad " << worst_g
                << "); the host at x + 1 ulp: sq " << ulp_sq << ", grad " << ulp_g << "\n";
      EXPECT_EQ(nonfinite, 0);
      EXPECT_LE(bad_sq, 3 * ulp_sq + batch / 200);
      EXPECT_LE(bad_g, 3 * ulp_g + batch / 100);
      // values only: the same sq as with the gradient
      gpu->violation_sq(d_x.data(), d_inst.data(), batch, d_sq.data(), nullptr, nullptr);
      d_sq.copy_to_host(sq_v.data(), sq_v.size());
      EXPECT_EQ(sq_v, sq_g);
    }
    // an instance out of range: NaN in that row, never another instance's answer
    const auto gpu = cuda::CudaBackend().prepare(ptrs);
    const int bad_instance = int(ptrs.size());
    cuda::DeviceBuffer<int> d_bad(1);
    d_bad.copy_from_host(&bad_instance, 1);
    gpu->violation_sq(d_x.data(), d_bad.data(), 1, d_sq.data(), d_g.data(), nullptr);
    float sq0 = 0;
    d_sq.copy_to_host(&sq0, 1);
    EXPECT_TRUE(std::isnan(sq0));
  }
#endif
}
