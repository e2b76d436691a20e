// The batched projector on the GPU (kernels/include/dgcs/cuda/batched_projector_gpu.h) against
// its CPU twin (dgcs::project_batched, batched.h) on fresh Rand seeds (Philox seed 7919, not the
// CPU tests' 0): 64 seeds on each of 2 easy scenes of every task. Skips, saying why, without
// CUDA or a GPU (the argument checks, which touch no device, run in every CUDA build).
//
// Tolerances. Both sides run the same method with the same settings and decisions; the thread
// kernel runs the CPU's very template (batched::project_one) in the same arithmetic order, the
// warp kernel (projection_warp.cuh) sums the merit, factors and solves in another order (a
// warp reduction, a right-looking Cholesky: ~1e-16 relative per step in double, as below).
// Beyond that they differ only where the compilers do: nvcc contracts
// a * b + c into one FMA (the host build does not), and CUDA's sin / cos / atan2 differ from
// glibc's by an ulp or two. In double that is ~1e-16 relative per evaluation. Where both
// iterations take the same discrete decisions (each trial accepted or refused alike, the same
// active rows and held bounds: seen as the same status and the same iteration count), the
// converging Gauss-Newton steps contract these differences, so x agrees far below the
// certification tolerance: we require |x_gpu - x_cpu| <= 1e-6 (max over x) on at least 95 % of
// the converged seeds with the same status and iterations (expected: all, at ~1e-10; the rest
// would be runs that parted and happen to stop after as many steps: each is printed, and so is
// the largest difference). Where a decision sits within rounding of its threshold
// (merit equal to the last digits, a row at -ineq_target) the two runs part and may stop at
// different points or with different statuses: allowed on at most 10 % of the seeds per task
// (status), and the certified counts may differ by at most max(2, 5 %). float + polish: float
// rounding (6e-8) moves the same decisions far more often: 25 % and max(3, 10 %); and x cannot
// agree to 1e-6: the float iterations stop where float stops (~1e-6 relative, amplified along
// the manifold by the steps' conditioning), and the double polish lands on the manifold near
// that float point, not on the double run's point. Measured on the H100 with the same status
// and iterations: |dx| median 9e-4, p90 5e-3 to 7e-3, max 0.03-0.1. So in float the median
// |dx| of the converged same-path seeds must be <= 1e-2: the two land on the same spot of the
// manifold at the scale of the seeds' spread (Rand seeds start ~0.5 away), which a wrong step
// or a wrong row would not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../cli_runner.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#if defined(DGCS_WITH_CUDA)
#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/cuda/device.h"
#endif

using namespace dgcs;

#if defined(DGCS_WITH_CUDA)
#define DGCS_REQUIRE_GPU() \
  if (dgcs::cuda::cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device (or no driver) here"
#else
#define DGCS_REQUIRE_GPU() GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)"
#endif

namespace {

constexpr std::uint64_t kFreshSeed = 7919;
constexpr int kSeeds = 64;

struct Instance {
  std::unique_ptr<Problem> problem;
  std::vector<std::vector<double>> seeds;
};

std::vector<Instance> instances(const std::string& task, int scenes = 2, int nseeds = kSeeds) {
  const TaskSpec& t = task_spec(task);
  std::vector<Instance> out;
  for (int s = 1; s <= scenes; ++s) {
    Instance in;
    in.problem = t.make_problem(t.sample_scene(std::uint64_t(s), Difficulty::kEasy));
    in.seeds = rand_seeds(*in.problem, t.reference_point(*in.problem), kFreshSeed, nseeds);
    out.push_back(std::move(in));
  }
  return out;
}

[[maybe_unused]] int certified_and_consistent(const Problem& p, const std::vector<ProjectionResult>& res) {
  int k = 0;
  for (const auto& r : res) {
    const double v = check_violation(p, r.x.data()).max_violation();
    EXPECT_EQ(r.feasible, v <= kFeasibilityTolerance) << r.status_name() << " " << v;
    EXPECT_DOUBLE_EQ(r.max_violation, v);
    k += r.feasible;
  }
  return k;
}

// The parity of one precision over every task; the fractions of the header.
[[maybe_unused]] void parity(const std::string& precision, double status_frac, double count_frac, int count_min,
                             const char* kernel_name = "auto") {
#if defined(DGCS_WITH_CUDA)
  const cuda::GpuProjectKernel kernel = std::string(kernel_name) == "thread" ? cuda::GpuProjectKernel::kThread
                                        : std::string(kernel_name) == "warp" ? cuda::GpuProjectKernel::kWarp
                                                                             : cuda::GpuProjectKernel::kAuto;
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    SCOPED_TRACE(std::string(task) + " " + precision);
    BatchedOptions o;
    o.threads = online_cpus();
    o.precision = precision;
    int seeds = 0, same_status = 0, same_path = 0, ok_cpu = 0, ok_gpu = 0, converged_same_path = 0, close = 0;
    double max_dx = 0;
    std::vector<double> dxs;
    const bool is_float = precision == "float";
    for (const Instance& in : instances(task)) {
      const auto cpu = project_batched(*in.problem, in.seeds, o);
      cuda::GpuProjectTimes times;
      const auto gpu = cuda::project_batched(*in.problem, in.seeds, o, nullptr, &times, kernel);
      ASSERT_EQ(gpu.size(), in.seeds.size());
      if (kernel != cuda::GpuProjectKernel::kAuto) EXPECT_STREQ(times.kernel, kernel_name);
      else EXPECT_STREQ(times.kernel, "warp") << "64 seeds fit on any device as warps";
      ok_cpu += certified_and_consistent(*in.problem, cpu);
      ok_gpu += certified_and_consistent(*in.problem, gpu);
      for (size_t i = 0; i < gpu.size(); ++i) {
        ++seeds;
        ASSERT_EQ(gpu[i].x.size(), cpu[i].x.size());
        if (gpu[i].status != cpu[i].status) continue;
        ++same_status;
        if (gpu[i].iterations != cpu[i].iterations) continue;
        ++same_path;
        double d = 0;
        for (size_t k = 0; k < gpu[i].x.size(); ++k) d = std::max(d, std::fabs(gpu[i].x[k] - cpu[i].x[k]));
        if (gpu[i].status == kStatusBatchedConverged) {
          ++converged_same_path;
          dxs.push_back(d);
          if (d <= 1e-6) ++close;
          else if (!is_float || d > 1e-2) std::printf("  parity %s %s: seed %zu, the same status and iterations, x differs by %.3g\n", task,
                           precision.c_str(), i, d);
          max_dx = std::max(max_dx, d);
        }
      }
    }
    std::printf("  parity %s %s: %d seeds, same status %d, same status and iterations %d, certified cpu %d gpu %d, "
                "max |dx| (converged, same path) %.3g\n",
                task, precision.c_str(), seeds, same_status, same_path, ok_cpu, ok_gpu, max_dx);
    EXPECT_GE(same_status, int(std::ceil((1 - status_frac) * seeds)));
    std::sort(dxs.begin(), dxs.end());
    const double median_dx = dxs.empty() ? 0 : dxs[dxs.size() / 2];
    std::printf("  parity %s %s: median |dx| (converged, same path) %.3g\n", task, precision.c_str(), median_dx);
    if (is_float) EXPECT_LE(median_dx, 1e-2) << "of " << converged_same_path;
    else EXPECT_GE(close, int(std::ceil(0.95 * converged_same_path))) << "of " << converged_same_path;
    EXPECT_LE(std::abs(ok_cpu - ok_gpu), std::max(count_min, int(std::ceil(count_frac * seeds))));
    EXPECT_GT(ok_gpu, 0);
  }
#else
  (void)precision, (void)status_frac, (void)count_frac, (void)count_min, (void)kernel_name;
#endif
}

}  // namespace

TEST(GpuBatchedProjector, DoubleMatchesTheCpuTwinOnFreshSeedsOfEveryTask) {
  DGCS_REQUIRE_GPU();
  parity("double", 0.10, 0.05, 2);
}

TEST(GpuBatchedProjector, FloatWithDoublePolishMatchesTheCpuTwin) {
  DGCS_REQUIRE_GPU();
  parity("float", 0.25, 0.10, 3);
}

// The thread-per-problem kernel (what auto runs for batches larger than the device holds as
// warps), forced on the same seeds, under the same rules.
TEST(GpuBatchedProjector, ThreadKernelMatchesTheCpuTwin) {
  DGCS_REQUIRE_GPU();
  parity("double", 0.10, 0.05, 2, "thread");
  parity("float", 0.25, 0.10, 3, "thread");
}

// One problem per seed of different instances: the same results, bit for bit, as one call per
// instance (the kernel's per-thread arithmetic does not depend on its neighbours).
TEST(GpuBatchedProjector, SeedsOfDifferentInstancesInOneCall) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    SCOPED_TRACE(task);
    const auto in = instances(task, 2, 24);
    std::vector<const Problem*> problems = {in[0].problem.get(), in[1].problem.get()};
    std::vector<std::vector<double>> seeds;
    std::vector<int> which;
    for (size_t i = 0; i < 24; ++i)
      for (int k = 0; k < 2; ++k) {
        seeds.push_back(in[size_t(k)].seeds[i]);
        which.push_back(k);
      }
    const auto mixed = cuda::project_batched(problems, which, seeds, BatchedOptions{});
    ASSERT_EQ(mixed.size(), seeds.size());
    for (int k = 0; k < 2; ++k) {
      const auto one = cuda::project_batched(*in[size_t(k)].problem, in[size_t(k)].seeds, BatchedOptions{});
      for (size_t i = 0; i < 24; ++i) {
        const ProjectionResult& a = mixed[2 * i + size_t(k)];
        EXPECT_EQ(a.x, one[i].x) << "instance " << k << " seed " << i;
        EXPECT_EQ(a.status, one[i].status);
        EXPECT_EQ(a.iterations, one[i].iterations);
        EXPECT_EQ(a.feasible, one[i].feasible);
      }
    }
  }
#endif
}

// Zero iterations certify nothing (Rand seeds are not solutions); a large batch runs in chunks
// and gives the same result per seed as a small one.
TEST(GpuBatchedProjector, ControlAndChunks) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  const auto in = instances("pick-place", 1, 40);
  BatchedOptions o;
  o.max_iter = 0;
  const auto none = cuda::project_batched(*in[0].problem, in[0].seeds, o);
  EXPECT_EQ(certified_and_consistent(*in[0].problem, none), 0);
  std::vector<std::vector<double>> many;
  for (int r = 0; r < cuda::kGpuProjectChunk / 40 + 2; ++r)
    for (const auto& s : in[0].seeds) many.push_back(s);
  ASSERT_GT(many.size(), size_t(cuda::kGpuProjectChunk));
  // Within one kernel a seed's result does not depend on the batch; the two kernels round
  // differently (the header), so each is compared with itself.
  for (const auto kernel : {cuda::GpuProjectKernel::kThread, cuda::GpuProjectKernel::kWarp}) {
    const bool thread = kernel == cuda::GpuProjectKernel::kThread;
    SCOPED_TRACE(thread ? "thread kernel" : "warp kernel");
    // one warp a problem on both sides: auto would give the small batch 8 warps and the big one 1,
    // which round the evaluation differently (WarpGroupsTakeTheOneWarpStepsUpToRounding)
    BatchedOptions one_warp;
    one_warp.gpu_warps_per_problem = 1;
    const auto small = cuda::project_batched(*in[0].problem, in[0].seeds, one_warp, nullptr, nullptr, kernel);
    cuda::GpuProjectTimes times;
    const auto big = cuda::project_batched(*in[0].problem, many, one_warp, nullptr, &times, kernel);
    EXPECT_STREQ(times.kernel, thread ? "thread" : "warp");
    ASSERT_EQ(big.size(), many.size());
    for (size_t i = 0; i < big.size(); i += 97) {
      EXPECT_EQ(big[i].x, small[i % 40].x) << "seed " << i;
      EXPECT_EQ(big[i].status, small[i % 40].status);
    }
    const size_t last = big.size() - 1;
    EXPECT_EQ(big[last].x, small[last % 40].x);
  }
  // auto: the warp kernel for 40 seeds (8 warps a problem) and for a chunk of 16384 (more than an
  // H100 or H200 holds as warps: 132 SMs x at most 32 blocks; one warp a problem), on every task
  // (handover: max_iter 0, only the choice is looked at).
  cuda::GpuProjectTimes t_small, t_big, t_handover;
  cuda::project_batched(*in[0].problem, in[0].seeds, BatchedOptions{}, nullptr, &t_small);
  cuda::project_batched(*in[0].problem, many, BatchedOptions{}, nullptr, &t_big);
  EXPECT_STREQ(t_small.kernel, "warp");
  EXPECT_EQ(t_small.warps_per_problem, 8);
  EXPECT_STREQ(t_big.kernel, "warp");
  EXPECT_EQ(t_big.warps_per_problem, 1);
  const auto ho = instances("handover", 1, 40);
  std::vector<std::vector<double>> many_ho;
  for (int r = 0; r < cuda::kGpuProjectChunk / 40 + 2; ++r)
    for (const auto& s : ho[0].seeds) many_ho.push_back(s);
  BatchedOptions zero;
  zero.max_iter = 0;
  cuda::project_batched(*ho[0].problem, many_ho, zero, nullptr, &t_handover);
  EXPECT_STREQ(t_handover.kernel, "warp");
  EXPECT_EQ(t_handover.warps_per_problem, 1);
#endif
}

// The warp kernel's evaluation modes against lane 0 alone (kWarpSerialEval). The blocks dealt to
// the lanes (LaneSink, kWarpLaneEval) run each block's very code on one lane: every seed's x,
// status and iteration count must be the same bits (a missed or doubled block, a stale table
// entry or a race would show). Every lane in every block with the searches over the lanes
// (kWarp, block_lanes.h) computes the same values in another code shape, which nvcc contracts
// into FMAs differently (EvaluationOpMatchesTheCpuInEveryMode bounds the values' difference), so
// its runs part from lane 0's where a decision sits within rounding: the CPU twin's criteria
// (the file's top): status the same on >= 90 % of the seeds, certified counts within max(2, 5 %)
// (float: 75 %, max(3, 10 %)), and where status and iterations agree |dx| <= 1e-6 on >= 95 %
// (float: median <= 1e-2).
TEST(GpuBatchedProjector, EvaluationOverTheLanesGivesTheSerialEvaluationsBits) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"})
    for (const char* precision : {"double", "float"}) {
      SCOPED_TRACE(std::string(task) + ", " + precision);
      const bool dbl = std::string(precision) == "double";
      const auto in = instances(task, 2, 48);
      BatchedOptions o;
      o.precision = precision;
      for (const auto& [kernel, name] : {std::pair<cuda::GpuProjectKernel, const char*>{cuda::GpuProjectKernel::kWarpLaneEval, "warp-lane-eval"},
                                         {cuda::GpuProjectKernel::kWarp, "warp"}}) {
        SCOPED_TRACE(name);
        const bool exact = kernel == cuda::GpuProjectKernel::kWarpLaneEval;
        int compared = 0, cert_l = 0, cert_s = 0, same_bits = 0, same_status = 0, same_path = 0, close = 0;
        std::vector<double> dxs;
        for (const auto& inst : in) {
          cuda::GpuProjectTimes tl, ts;
          const auto lanes = cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &tl, kernel);
          const auto serial =
              cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &ts, cuda::GpuProjectKernel::kWarpSerialEval);
          EXPECT_STREQ(tl.kernel, name);
          EXPECT_STREQ(ts.kernel, "warp-serial-eval");
          ASSERT_EQ(lanes.size(), serial.size());
          for (size_t i = 0; i < lanes.size(); ++i) {
            const bool status = lanes[i].status == serial[i].status;
            const bool path = status && lanes[i].iterations == serial[i].iterations;
            const bool bits = path && lanes[i].x == serial[i].x;
            if (exact) {
              EXPECT_TRUE(bits) << "seed " << i << ": status " << lanes[i].status << " / " << serial[i].status
                                << ", iterations " << lanes[i].iterations << " / " << serial[i].iterations;
            }
            same_bits += bits;
            same_status += status;
            ++compared;
            cert_l += lanes[i].feasible;
            cert_s += serial[i].feasible;
            if (path && lanes[i].status == kStatusBatchedConverged) {
              double dx = 0;
              for (size_t k = 0; k < lanes[i].x.size(); ++k) dx = std::max(dx, std::abs(lanes[i].x[k] - serial[i].x[k]));
              dxs.push_back(dx);
              ++same_path;
              close += dx <= 1e-6;
            }
          }
        }
        std::printf("  %s %s %s: %d seeds, same bits %d, same status %d, certified %d / %d (lane 0)\n", name, task, precision,
                    compared, same_bits, same_status, cert_l, cert_s);
        EXPECT_EQ(compared, 96);
        EXPECT_GT(cert_s, 0) << "no seed certified: the comparison says little";
        if (exact) continue;
        EXPECT_GE(same_status, (dbl ? 0.9 : 0.75) * compared);
        EXPECT_LE(std::abs(cert_l - cert_s), std::max(dbl ? 2 : 3, int((dbl ? 0.05 : 0.1) * compared)));
        ASSERT_FALSE(dxs.empty());
        std::sort(dxs.begin(), dxs.end());
        if (dbl) EXPECT_GE(close, 0.95 * same_path);
        else EXPECT_LE(dxs[dxs.size() / 2], 1e-2);
      }
    }
#endif
}

// The warp kernel's stop rule (BatchedOptions::stop_after_converged K): once K problems of the
// call converged, the others stop. A problem's arithmetic does not depend on the others, so every
// result is either Batched_Cancelled or the very bits of the run without the rule; at least K
// converged; and with 64 seeds whose iteration counts spread from ~10 to the stall and max_iter
// rules' 100+, some were still running when the first converged (cancelled >= 1). The thread
// kernel ignores the rule (the same bits as without it).
TEST(GpuBatchedProjector, StopAfterConvergedCancelsTheRestAndKeepsTheBitsOfWhatRan) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"})
    for (const int k : {1, 5}) {
      SCOPED_TRACE(std::string(task) + ", K " + std::to_string(k));
      const auto in = instances(task, 1, 64);
      BatchedOptions o;
      const auto full = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kWarp);
      o.stop_after_converged = k;
      const auto stopped = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kWarp);
      ASSERT_EQ(stopped.size(), full.size());
      int cancelled = 0, converged = 0, full_converged = 0;
      for (size_t i = 0; i < full.size(); ++i) {
        full_converged += full[i].status == kStatusBatchedConverged;
        if (stopped[i].status == kStatusBatchedCancelled) {
          ++cancelled;
          EXPECT_FALSE(stopped[i].feasible && stopped[i].max_violation > kFeasibilityTolerance);
          continue;
        }
        converged += stopped[i].status == kStatusBatchedConverged;
        EXPECT_EQ(stopped[i].x, full[i].x) << "seed " << i;
        EXPECT_EQ(stopped[i].status, full[i].status) << "seed " << i;
        EXPECT_EQ(stopped[i].iterations, full[i].iterations) << "seed " << i;
      }
      std::printf("  stop rule %s K %d: %d converged, %d cancelled of 64 (%d converge without the rule)\n", task, k, converged,
                  cancelled, full_converged);
      ASSERT_GE(full_converged, k) << "too few converge at all: the test says little";
      EXPECT_GE(converged, k);
      EXPECT_GE(cancelled, 1);
      const auto thread = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kThread);
      o.stop_after_converged = 0;
      const auto thread_full = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kThread);
      for (size_t i = 0; i < thread.size(); ++i) EXPECT_EQ(thread[i].x, thread_full[i].x) << "thread kernel, seed " << i;
    }
#endif
}

// The warp kernel's evaluation as an op (evaluate_warp) in each mode against the CPU's evaluation
// (Problem::evaluate) at fresh Rand points, and the modes against each other. Tolerances: the CPU
// and GPU builds differ by FMA contraction and libm (the file's top), ~1e-16 relative per
// operation, and a row is a chain of ~100 (the kinematics, a distance): so double agrees to
// 1e-10 (1 + |v|) with a wide margin, while a wrong candidate (another sphere, pair or corner)
// or a missed block moves a row by ~1e-3 or more. Float (the float parameters on both sides,
// x rounded alike): 6e-8 per operation over the same chains, 1e-3 (1 + |v|) (J's entries are up to
// ~1 m, the values below 1e-4 m apart on the measured points). The modes against each other:
// the same arithmetic in another code shape, so the same tolerances; the exact-equal share is printed.
TEST(GpuBatchedProjector, EvaluationOpMatchesTheCpuInEveryMode) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"})
    for (const char* precision : {"double", "float"}) {
      SCOPED_TRACE(std::string(task) + ", " + precision);
      const bool dbl = std::string(precision) == "double";
      const double tol = dbl ? 1e-10 : 1e-3;
      const auto in = instances(task, 2, 32);
      long compared = 0, equal = 0;
      double worst_cpu = 0, worst_modes = 0;
      for (const auto& inst : in) {
        const Problem& p = *inst.problem;
        const int m = p.num_constraints(), nnz = p.jacobian_nnz();
        std::vector<std::vector<double>> cf, cJ;
        for (const auto& x : inst.seeds) {
          std::vector<double> f(static_cast<size_t>(m)), J(static_cast<size_t>(nnz));
          if (dbl) {
            p.evaluate(x.data(), f.data(), J.data());
          } else {
            std::vector<float> xf(x.begin(), x.end()), ff(static_cast<size_t>(m)), Jf(static_cast<size_t>(nnz));
            p.evaluate(xf.data(), ff.data(), Jf.data());
            f.assign(ff.begin(), ff.end());
            J.assign(Jf.begin(), Jf.end());
          }
          cf.push_back(f);
          cJ.push_back(J);
        }
        std::vector<std::vector<double>> sf, sJ;
        cuda::evaluate_warp(p, inst.seeds, cuda::GpuProjectKernel::kWarpSerialEval, precision, &sf, &sJ);
        for (const auto kernel : {cuda::GpuProjectKernel::kWarpSerialEval, cuda::GpuProjectKernel::kWarpLaneEval,
                                  cuda::GpuProjectKernel::kWarp}) {
          std::vector<std::vector<double>> gf, gJ;
          cuda::evaluate_warp(p, inst.seeds, kernel, precision, &gf, &gJ);
          ASSERT_EQ(gf.size(), inst.seeds.size());
          for (size_t i = 0; i < gf.size(); ++i) {
            ASSERT_EQ(gf[i].size(), size_t(m));
            ASSERT_EQ(gJ[i].size(), size_t(nnz));
            auto check = [&](const std::vector<double>& a, const std::vector<double>& cpu, const std::vector<double>& ser,
                             const char* what) {
              for (size_t k = 0; k < a.size(); ++k) {
                const double dc = std::abs(a[k] - cpu[k]) / (1 + std::abs(cpu[k]));
                const double ds = std::abs(a[k] - ser[k]) / (1 + std::abs(ser[k]));
                worst_cpu = std::max(worst_cpu, dc);
                worst_modes = std::max(worst_modes, ds);
                EXPECT_LE(dc, tol) << what << "[" << k << "] of point " << i << ": gpu " << a[k] << ", cpu " << cpu[k];
                EXPECT_LE(ds, tol) << what << "[" << k << "] of point " << i << ": " << a[k] << ", lane 0 " << ser[k];
                ++compared;
                equal += a[k] == ser[k];
              }
            };
            check(gf[i], cf[i], sf[i], "f");
            check(gJ[i], cJ[i], sJ[i], "J");
          }
        }
      }
      std::printf("  evaluate_warp %s %s: %ld values, %.4f equal to lane 0's bits; worst vs cpu %.2e, vs lane 0 %.2e\n",
                  task, precision, compared, double(equal) / double(std::max(1L, compared)), worst_cpu, worst_modes);
      EXPECT_GT(compared, 0);
    }
  std::vector<std::vector<double>> f, J;
  const auto in = instances("pick-place", 1, 2);
  EXPECT_THROW(cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kThread, "double", &f, &J), Error);
  EXPECT_THROW(cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kWarp, "half", &f, &J), Error);
  EXPECT_THROW(cuda::evaluate_warp(*in[0].problem, {std::vector<double>(3, 0.0)}, cuda::GpuProjectKernel::kWarp, "double", &f, &J),
               Error);
#endif
}

// Several warps a problem (BatchedOptions::gpu_warps_per_problem, projection_warp.cuh's Group):
// the evaluation's blocks dealt to the warps run the one-warp code on the same inputs; the
// assembly and the factorization give every entry the same operations in the same order whatever
// the group, and warp 0 takes the merit and the solves as one warp does. What differs is nvcc's
// contraction of a * b + c in the group kernels' evaluation (measured on an H200: 0.1-0.7 % of f
// and J one rounding apart from one warp's, the same values for 2, 4 and 8 warps), so: f and J
// within the evaluation op's tolerances (the test above) and >= 99 % bit-equal; projections with
// the same status on >= 97 % of the seeds (measured 100 %), the same certified count within
// max(2, 3 %) (measured equal) and |dx| <= 1e-6 on >= 95 % of the seeds that converged in the
// same iterations. A wrong deal (a block computed twice or never) or a missing sync (a read before
// the owner's write) moves f by far more. Auto gives a small batch several warps; the stop rule
// holds with groups (cancelled, or the bits of the run without it).
TEST(GpuBatchedProjector, WarpGroupsTakeTheOneWarpStepsUpToRounding) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    SCOPED_TRACE(task);
    const auto in = instances(task, 2, 48);
    for (const char* precision : {"double", "float"}) {
      std::vector<std::vector<double>> f1, J1;
      cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kWarp, precision, &f1, &J1, 1);
      for (const int w : {2, 4, 8}) {
        std::vector<std::vector<double>> fw, Jw;
        cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kWarp, precision, &fw, &Jw, w);
        ASSERT_EQ(fw.size(), f1.size());
        const double tol = std::string(precision) == "double" ? 1e-10 : 1e-3;
        long values = 0, equal = 0;
        double worst = 0;
        auto cmp = [&](const std::vector<double>& a, const std::vector<double>& b) {
          ASSERT_EQ(a.size(), b.size());
          for (size_t k = 0; k < a.size(); ++k, ++values) {
            equal += a[k] == b[k];
            worst = std::max(worst, std::abs(a[k] - b[k]) / (1 + std::abs(b[k])));
          }
        };
        for (size_t i = 0; i < fw.size(); ++i) {
          cmp(fw[i], f1[i]);
          cmp(Jw[i], J1[i]);
        }
        std::printf("  evaluate_warp %s %s, %d warps: %ld of %ld values equal to one warp's bits, worst %.2e\n", task, precision,
                    w, equal, values, worst);
        EXPECT_LE(worst, tol) << w << " warps, " << precision;
        EXPECT_GE(equal, 0.99 * double(values)) << w << " warps, " << precision;
      }
    }
    BatchedOptions o;
    o.gpu_warps_per_problem = 1;
    std::vector<std::vector<ProjectionResult>> one;
    for (const auto& inst : in) one.push_back(cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kWarp));
    for (const int w : {2, 4, 8}) {
      o.gpu_warps_per_problem = w;
      int seeds = 0, same_status = 0, same_bits = 0, cert1 = 0, certw = 0, same_path = 0, close = 0;
      for (size_t s = 0; s < in.size(); ++s) {
        cuda::GpuProjectTimes t;
        const auto r = cuda::project_batched(*in[s].problem, in[s].seeds, o, nullptr, &t, cuda::GpuProjectKernel::kWarp);
        EXPECT_EQ(t.warps_per_problem, w);
        ASSERT_EQ(r.size(), one[s].size());
        for (size_t i = 0; i < r.size(); ++i) {
          ++seeds;
          same_status += r[i].status == one[s][i].status;
          same_bits += r[i].status == one[s][i].status && r[i].iterations == one[s][i].iterations && r[i].x == one[s][i].x;
          if (r[i].status == one[s][i].status && r[i].iterations == one[s][i].iterations &&
              r[i].status == kStatusBatchedConverged) {
            double dx = 0;
            for (size_t k = 0; k < r[i].x.size(); ++k) dx = std::max(dx, std::abs(r[i].x[k] - one[s][i].x[k]));
            ++same_path;
            close += dx <= 1e-6;
          }
          cert1 += one[s][i].feasible;
          certw += r[i].feasible;
        }
      }
      std::printf("  %s, %d warps a problem: %d seeds, same status %d, same bits %d, converged in the same iterations %d "
                  "(|dx| <= 1e-6: %d), certified %d (one warp %d)\n",
                  task, w, seeds, same_status, same_bits, same_path, close, certw, cert1);
      EXPECT_GE(same_status, 0.97 * seeds);
      EXPECT_LE(std::abs(certw - cert1), std::max(2, int(0.03 * seeds)));
      EXPECT_GE(close, 0.95 * same_path);
      EXPECT_GT(same_path, 0);
      EXPECT_GT(cert1, 0);
    }
    // auto: 16 seeds take several warps each; the one-warp baselines and the thread kernel do not
    BatchedOptions a;
    const std::vector<std::vector<double>> few(in[0].seeds.begin(), in[0].seeds.begin() + 16);
    cuda::GpuProjectTimes ta, ts, tt;
    cuda::project_batched(*in[0].problem, few, a, nullptr, &ta, cuda::GpuProjectKernel::kWarp);
    cuda::project_batched(*in[0].problem, few, a, nullptr, &ts, cuda::GpuProjectKernel::kWarpSerialEval);
    cuda::project_batched(*in[0].problem, few, a, nullptr, &tt, cuda::GpuProjectKernel::kThread);
    EXPECT_GT(ta.warps_per_problem, 1);
    EXPECT_EQ(ts.warps_per_problem, 1);
    EXPECT_EQ(tt.warps_per_problem, 0);
    // the stop rule with groups: cancelled, or the bits of the run without the rule
    o.gpu_warps_per_problem = 4;
    const auto full = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kWarp);
    o.stop_after_converged = 1;
    const auto stopped = cuda::project_batched(*in[0].problem, in[0].seeds, o, nullptr, nullptr, cuda::GpuProjectKernel::kWarp);
    int cancelled = 0, converged = 0;
    for (size_t i = 0; i < full.size(); ++i) {
      if (stopped[i].status == kStatusBatchedCancelled) {
        ++cancelled;
        continue;
      }
      converged += stopped[i].status == kStatusBatchedConverged;
      EXPECT_EQ(stopped[i].x, full[i].x) << "seed " << i;
    }
    EXPECT_GE(converged, 1);
    EXPECT_GE(cancelled, 1);
  }
  std::vector<std::vector<double>> f, J;
  const auto in = instances("pick-place", 1, 2);
  EXPECT_THROW(cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kWarp, "double", &f, &J, 3), Error);
  EXPECT_THROW(cuda::evaluate_warp(*in[0].problem, in[0].seeds, cuda::GpuProjectKernel::kWarpSerialEval, "double", &f, &J, 4),
               Error);
  BatchedOptions bad;
  bad.gpu_warps_per_problem = 3;
  EXPECT_THROW(cuda::project_batched(*in[0].problem, in[0].seeds, bad), Error);
#endif
}

// The warp kernel's assembly of J^T J gathers (each thread its entries, summed over the blocks that
// hold both columns, in block order and row order: warp::assemble_gather) where it scattered
// (one block after another, a thread per (column, column) pair): the same additions in the same
// order, so the same bits on every seed. kWarp gathers from kGatherFromWarps (4) warps a problem
// and scatters below, so the two are compared at 4 and 8 warps (1 and 8 passed on an H100 on
// 2026-12-25, before the rule). A list missing a block, a block out of order or a wrong column
// offset breaks the equality.
TEST(GpuBatchedProjector, GatheredAssemblyGivesTheScatterBits) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"})
    for (const int w : {4, 8}) {
      SCOPED_TRACE(std::string(task) + ", " + std::to_string(w) + " warps");
      BatchedOptions o;
      o.gpu_warps_per_problem = w;
      int seeds = 0, same = 0, cert = 0;
      for (const auto& inst : instances(task, 2, 48)) {
        cuda::GpuProjectTimes tg, ts;
        const auto gat = cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &tg, cuda::GpuProjectKernel::kWarp);
        const auto sca =
            cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &ts, cuda::GpuProjectKernel::kWarpScatterAssembly);
        EXPECT_STREQ(tg.kernel, "warp");
        EXPECT_STREQ(ts.kernel, "warp-scatter-assembly");
        EXPECT_EQ(ts.warps_per_problem, w);
        ASSERT_EQ(gat.size(), sca.size());
        for (size_t i = 0; i < gat.size(); ++i) {
          ++seeds;
          const bool eq = gat[i].status == sca[i].status && gat[i].iterations == sca[i].iterations && gat[i].x == sca[i].x;
          same += eq;
          cert += gat[i].feasible;
          EXPECT_TRUE(eq) << "seed " << i << ": status " << gat[i].status << " / " << sca[i].status << ", iterations "
                          << gat[i].iterations << " / " << sca[i].iterations;
        }
      }
      std::printf("  gathered assembly %s, %d warps: %d of %d seeds the scatter form's bits, %d certified\n", task, w, same,
                  seeds, cert);
      EXPECT_GT(cert, 0);
    }
#endif
}

// The hybrid on the GPU: every path's result certified, the paths account for every seed, and
// Ipopt ran only on what the GPU left.
TEST(GpuBatchedProjector, HybridSendsWhatItLeavesToIpopt) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  const auto in = instances("handover", 1, 16);
  HybridOptions h;
  h.pool.workers = 2;
  h.ipopt.time_budget_ms = 0;
  std::vector<ProjectionPath> paths;
  const auto first = cuda::project_batched(*in[0].problem, in[0].seeds, h.batched);
  const auto res = cuda::project_hybrid(*in[0].problem, in[0].seeds, h, &paths);
  ASSERT_EQ(res.size(), 16u);
  ASSERT_EQ(paths.size(), 16u);
  int gpu_ok = 0, hybrid_ok = certified_and_consistent(*in[0].problem, res);
  for (size_t i = 0; i < 16; ++i) {
    gpu_ok += first[i].feasible;
    EXPECT_EQ(paths[i] == ProjectionPath::kBatched, first[i].feasible) << "seed " << i;
    if (first[i].feasible) {
      EXPECT_EQ(res[i].x, first[i].x);
    }
  }
  EXPECT_GE(hybrid_ok, gpu_ok);
#endif
}

// `dgcs solve --projector gpu` (and auto, which takes the GPU here): the report names the
// projector and the paths ("gpu", "gpu+ipopt", "ipopt"), every kept sample certified.
TEST(GpuBatchedProjector, CliProjectorGpu) {
  DGCS_REQUIRE_GPU();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dgcs_gpu_projector_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const TaskSpec& t = task_spec("pick-place");
  save_scene((dir / "scene.json").string(), t.sample_scene(1, Difficulty::kEasy));
  for (const std::string p : {"gpu", "auto"}) {
    const auto run = test::run_cli("solve '" + (dir / "scene.json").string() + "' --n 8 --workers 2 --projector " + p +
                                   " --out '" + (dir / "s.npz").string() + "' --report '" + (dir / "r.json").string() + "'");
    ASSERT_EQ(run.status, 0) << run.out;
    const auto rep = nlohmann::json::parse(read_file((dir / "r.json").string()));
    EXPECT_EQ(rep["projector"], p);
    int n = 0;
    for (const auto& [k, v] : rep["path_counts"].items()) {
      EXPECT_TRUE(k == "gpu" || k == "gpu+ipopt" || k == "ipopt") << k;
      n += v.get<int>();
    }
    EXPECT_EQ(n, 8) << rep["path_counts"].dump();
    EXPECT_GT(rep["n_feasible"].get<int>(), 0);
    EXPECT_LE(rep["max_violation"].get<double>(), 1e-6);
  }
  std::filesystem::remove_all(dir);
}

// Argument errors, raised before any device work (run in every CUDA build, GPU or not).
TEST(GpuBatchedProjector, ErrorsNameTheSeedTheInstanceAndTheTask) {
#if !defined(DGCS_WITH_CUDA)
  GTEST_SKIP() << "dgcs was built without CUDA (DGCS_WITH_CUDA is not defined)";
#else
  const auto in = instances("pick-place", 1, 3);
  auto seeds = in[0].seeds;
  EXPECT_TRUE(cuda::project_batched(*in[0].problem, {}, BatchedOptions{}).empty());
  seeds[1].pop_back();
  try {
    cuda::project_batched(*in[0].problem, seeds, BatchedOptions{});
    ADD_FAILURE() << "a short seed was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("seed 1"), std::string::npos) << e.what();
  }
  try {
    cuda::project_batched({in[0].problem.get()}, {0, 3, 0}, in[0].seeds, BatchedOptions{});
    ADD_FAILURE() << "an instance index out of range was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("instance 3"), std::string::npos) << e.what();
  }
  BatchedOptions bad;
  bad.precision = "half";
  EXPECT_THROW(cuda::project_batched(*in[0].problem, in[0].seeds, bad), Error);
  const TaskSpec& other = task_spec("handover");
  const auto ho = other.make_problem(other.sample_scene(1, Difficulty::kEasy));
  try {
    cuda::project_batched({in[0].problem.get(), ho.get()}, {0, 0, 0}, in[0].seeds, BatchedOptions{});
    ADD_FAILURE() << "problems of two tasks were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not of the first problem's task"), std::string::npos) << e.what();
  }
#endif
}

// `dgcs dataset generate --projector gpu`: a shard's instances in rounds on the GPU's thread
// kernel; every stored solution re-checked by inspect; the bytes do not depend on the host
// threads that certify nor on --gpus (1 here: the only count a one-GPU machine can run).
TEST(GpuBatchedProjector, DatasetGenerateProjectsOnTheGpu) {
  DGCS_REQUIRE_GPU();
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("dgcs_gpu_dataset_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const std::string spec = " --task handover --problems 4 --solutions 2 --test-problems 1 --test-solutions 4 --shard-size 2"
                           " --seed 5 --max-attempts 48 --projector gpu --quiet";
  auto run = test::run_cli("dataset generate --out '" + (dir / "a").string() + "' --workers 2" + spec);
  ASSERT_EQ(run.status, 0) << run.out;
  run = test::run_cli("dataset inspect --json '" + (dir / "a").string() + "'");
  ASSERT_EQ(run.status, 0) << run.out;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j.at("checksums"), "ok");
  EXPECT_LE(j.at("max_violation").get<double>(), 1e-6);
  EXPECT_GT(j.at("train").at("solutions").get<int>(), 0) << run.out;
  run = test::run_cli("dataset generate --out '" + (dir / "b").string() + "' --workers 5 --gpus 1" + spec);
  ASSERT_EQ(run.status, 0) << run.out;
  int compared = 0;
  for (const char* split : {"train", "test"})
    for (const auto& e : std::filesystem::directory_iterator(dir / "a" / split)) {
      const std::string name = e.path().filename().string();
      if (name.find(".stats.") != std::string::npos || name.find(".record.") != std::string::npos) continue;
      EXPECT_TRUE(read_file(e.path().string()) == read_file((dir / "b" / split / name).string())) << split << "/" << name;
      ++compared;
    }
  EXPECT_EQ(compared, 3 * 3);
  std::filesystem::remove_all(dir);
}
