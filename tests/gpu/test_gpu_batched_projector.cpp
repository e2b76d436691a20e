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
    const auto small = cuda::project_batched(*in[0].problem, in[0].seeds, BatchedOptions{}, nullptr, nullptr, kernel);
    cuda::GpuProjectTimes times;
    const auto big = cuda::project_batched(*in[0].problem, many, BatchedOptions{}, nullptr, &times, kernel);
    EXPECT_STREQ(times.kernel, thread ? "thread" : "warp");
    ASSERT_EQ(big.size(), many.size());
    for (size_t i = 0; i < big.size(); i += 97) {
      EXPECT_EQ(big[i].x, small[i % 40].x) << "seed " << i;
      EXPECT_EQ(big[i].status, small[i % 40].status);
    }
    const size_t last = big.size() - 1;
    EXPECT_EQ(big[last].x, small[last % 40].x);
  }
  // auto: the warp kernel for 40 seeds, the thread kernel for a chunk of 16384 (more than an
  // H100 or H200 holds as warps: 132 SMs x at most 32 blocks).
  cuda::GpuProjectTimes t_small, t_big;
  cuda::project_batched(*in[0].problem, in[0].seeds, BatchedOptions{}, nullptr, &t_small);
  cuda::project_batched(*in[0].problem, many, BatchedOptions{}, nullptr, &t_big);
  EXPECT_STREQ(t_small.kernel, "warp");
  EXPECT_STREQ(t_big.kernel, "thread");
#endif
}

// The warp kernel's evaluation dealt to the lanes (LaneSink, kWarpLaneEval) against lane 0 alone
// (kWarp): each block is the same code on the same inputs on either lane, so
// every seed's x, status and iteration count must be the same bits, in double and in float, on
// every task (a missed or doubled block, a stale table entry or a race would show here).
TEST(GpuBatchedProjector, EvaluationOverTheLanesGivesTheSerialEvaluationsBits) {
  DGCS_REQUIRE_GPU();
#if defined(DGCS_WITH_CUDA)
  for (const char* task : {"pick-place", "handover", "assembly"})
    for (const char* precision : {"double", "float"}) {
      SCOPED_TRACE(std::string(task) + ", " + precision);
      const auto in = instances(task, 2, 48);
      BatchedOptions o;
      o.precision = precision;
      int compared = 0, certified = 0;
      for (const auto& inst : in) {
        cuda::GpuProjectTimes tl, ts;
        const auto lanes =
            cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &tl, cuda::GpuProjectKernel::kWarpLaneEval);
        const auto serial = cuda::project_batched(*inst.problem, inst.seeds, o, nullptr, &ts, cuda::GpuProjectKernel::kWarp);
        EXPECT_STREQ(tl.kernel, "warp-lane-eval");
        EXPECT_STREQ(ts.kernel, "warp");
        ASSERT_EQ(lanes.size(), serial.size());
        for (size_t i = 0; i < lanes.size(); ++i) {
          EXPECT_EQ(lanes[i].x, serial[i].x) << "seed " << i;
          EXPECT_EQ(lanes[i].status, serial[i].status) << "seed " << i;
          EXPECT_EQ(lanes[i].iterations, serial[i].iterations) << "seed " << i;
          ++compared;
          certified += lanes[i].feasible;
        }
      }
      EXPECT_EQ(compared, 96);
      EXPECT_GT(certified, 0) << "no seed certified: the comparison says little";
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
