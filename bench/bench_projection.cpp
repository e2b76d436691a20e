// Projections per second against the number of worker processes, on sampled Pick-and-Place
// scenes with Rand seeds; per-solve time distribution, iterations, success rate (as counters).
//
//   build/bench/bench_projection --benchmark_out=out/bench/projection.json
// Environment: DGCS_BENCH_SCENES (default 4 scenes, seeds 1..S), DGCS_BENCH_SEEDS (Rand seeds
// per scene, default 32), DGCS_BENCH_MAX_WORKERS (default: online CPUs), DGCS_BENCH_LINEAR_SOLVER
// (ProjectionOptions::linear_solver of Projection/ and ProjectionConfig/, default: the default).
// Benchmarks:
//   Projection/workers:W      the default options (L-BFGS, adaptive mu, MUMPS), W = 1 .. max
//   ProjectionConfig/...      the Hessian and mu-strategy variants at max workers
//   ProjectionSolver/S        linear_solver S (dense, mumps) at 1 and max workers
//   ProjectionThreads/threads:T  project_all_threads (one process, T threads, dense)
// Each runs exactly once (Iterations(1)): one pass over every scene and seed.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/pick_place_task.h"
#include "dgcs/scenes/pick_place_sampler.h"

namespace {

int env_int(const char* name, int dflt) {
  const char* v = std::getenv(name);
  return v && *v ? std::max(1, std::atoi(v)) : dflt;
}

struct Instance {
  std::unique_ptr<dgcs::PickPlaceProblem> problem;
  std::vector<std::vector<double>> seeds;
};

const std::vector<Instance>& instances() {
  static const std::vector<Instance> all = [] {
    std::vector<Instance> v;
    const int scenes = env_int("DGCS_BENCH_SCENES", 4), seeds = env_int("DGCS_BENCH_SEEDS", 32);
    for (int s = 1; s <= scenes; ++s) {
      Instance in;
      in.problem = std::make_unique<dgcs::PickPlaceProblem>(dgcs::sample_pick_place_scene(std::uint64_t(s)));
      in.seeds = dgcs::rand_seeds(*in.problem, 0, seeds);
      v.push_back(std::move(in));
    }
    return v;
  }();
  return all;
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size(), size_t(std::max(1.0, std::ceil(p * double(v.size()))))) - 1];
}

void run(benchmark::State& state, int workers, dgcs::ProjectionOptions opt, bool threads = false) {
  std::vector<double> ms, iters;
  size_t feasible = 0, total = 0;
  for (auto _ : state) {
    for (const auto& in : instances()) {
      dgcs::PoolOptions po;
      po.workers = workers;
      const auto res = threads ? dgcs::project_all_threads(*in.problem, in.seeds, opt, workers)
                               : dgcs::project_all(*in.problem, in.seeds, opt, po);
      for (const auto& r : res) {
        ms.push_back(r.wall_ms);
        iters.push_back(r.iterations);
        feasible += r.feasible;
        ++total;
      }
    }
  }
  state.counters["projections_per_s"] = benchmark::Counter(double(total), benchmark::Counter::kIsRate);
  state.counters["workers"] = workers;
  state.counters["success_rate"] = total ? double(feasible) / double(total) : 0;
  state.counters["median_ms"] = pct(ms, 0.5);
  state.counters["p95_ms"] = pct(ms, 0.95);
  state.counters["max_ms"] = pct(ms, 1.0);
  state.counters["median_iter"] = pct(iters, 0.5);
  state.counters["p95_iter"] = pct(iters, 0.95);
  state.counters["solves"] = double(total);
}

}  // namespace

int main(int argc, char** argv) {
  const int max_workers = env_int("DGCS_BENCH_MAX_WORKERS", dgcs::online_cpus());
  dgcs::ProjectionOptions base;
  base.time_budget_ms = 0;  // no wall-clock cut: every solve runs to Ipopt's own end (max_iter)
  if (const char* ls = std::getenv("DGCS_BENCH_LINEAR_SOLVER"); ls && *ls) base.linear_solver = ls;
  for (int w = 1; w <= max_workers; w = w < 4 ? w + 1 : w * 2) {
    benchmark::RegisterBenchmark(("Projection/workers:" + std::to_string(w)).c_str(),
                                 [w, base](benchmark::State& s) { run(s, w, base); })
        ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
    if (w < max_workers && (w < 4 ? w + 1 : w * 2) > max_workers) {
      const int m = max_workers;
      benchmark::RegisterBenchmark(("Projection/workers:" + std::to_string(m)).c_str(),
                                   [m, base](benchmark::State& s) { run(s, m, base); })
          ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
    }
  }
  struct Config { const char* name; dgcs::HessianMode h; const char* mu; };
  for (const Config& c : {Config{"lbfgs-adaptive", dgcs::HessianMode::kLimitedMemory, "adaptive"},
                          Config{"lbfgs-monotone", dgcs::HessianMode::kLimitedMemory, "monotone"},
                          Config{"objective-adaptive", dgcs::HessianMode::kObjectiveOnly, "adaptive"},
                          Config{"objective-monotone", dgcs::HessianMode::kObjectiveOnly, "monotone"}}) {
    dgcs::ProjectionOptions o = base;
    o.hessian = c.h;
    o.mu_strategy = c.mu;
    benchmark::RegisterBenchmark((std::string("ProjectionConfig/") + c.name).c_str(),
                                 [max_workers, o](benchmark::State& s) { run(s, max_workers, o); })
        ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  for (const char* solver : {"dense", "mumps"})
    for (int w : {1, max_workers}) {
      dgcs::ProjectionOptions o = base;
      o.linear_solver = solver;
      benchmark::RegisterBenchmark((std::string("ProjectionSolver/") + solver + "/workers:" + std::to_string(w)).c_str(),
                                   [w, o](benchmark::State& s) { run(s, w, o); })
          ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
      if (max_workers == 1) break;
    }
  // The same pool on threads of one process (linear solver dense; with and without
  // LD_PRELOAD=libdgcs_rusage_thread.so, which answers Ipopt's getrusage per thread).
  for (int w : {1, 2, 4, 8, 16}) {
    if (w > max_workers) break;
    dgcs::ProjectionOptions o = base;
    o.linear_solver = "dense";
    benchmark::RegisterBenchmark(("ProjectionThreads/threads:" + std::to_string(w)).c_str(),
                                 [w, o](benchmark::State& s) { run(s, w, o, true); })
        ->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
