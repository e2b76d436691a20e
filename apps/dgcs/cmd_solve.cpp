// `dgcs solve F.json --seeder rand|rand-data --n N --workers W --out S.npz [--report R.json]
//  [--data D.npz] [--seed S] [--max-iter K] [--time-budget-ms B] [--hessian lbfgs|fd|objective]`:
// seeds (the paper's Rand / Rand Data baselines, section 6.4), projects them with Ipopt in
// worker processes, prints the summary and writes every result (docs/solve-format.md).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "projection_npz.h"
#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/io/solutions_file.h"
#include "dgcs/scenes/task.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "seed_ranking.h"
#include "device_option.h"
#include "projector_choice.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;

// Nearest-rank percentile of v (p in [0, 1]); 0 for an empty v.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = size_t(std::max(1.0, std::ceil(p * double(v.size()))));
  return v[std::min(k, v.size()) - 1];
}

void check_parent_dir(const std::string& path, const std::string& what) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent))
    throw dgcs::Error(what + " '" + path + "': the folder '" + parent.string() + "' does not exist");
}


int run_solve(const std::vector<std::string>& argv) {
  using namespace dgcs;
  Args args(argv, {"seeder", "n", "workers", "out", "report", "data", "seed", "max-iter", "time-budget-ms", "hessian", "mu-strategy", "linear-solver", "lbfgs-history", "projector", "stop-after", "gpus", "rank-from", "min-distance"});
  args.expect_positional(1, "one scene file (F.json)");
  const std::string scene_path = args.positional()[0];
  const std::string seeder = args.get("seeder").value_or("rand");
  if (seeder != "rand" && seeder != "rand-data")
    throw UsageError{"--seeder must be rand or rand-data, got '" + seeder + "'"};
  const long long n = cli::parse_int(args.get("n").value_or("100"), "--n");
  if (n < 1 || n > 100000000) throw UsageError{"--n must be in 1 .. 1e8, got " + std::to_string(n)};
  const long long workers = args.get("workers") ? cli::parse_int(*args.get("workers"), "--workers") : online_cpus();
  if (workers < 0 || workers > 4096) throw UsageError{"--workers must be in 0 .. 4096 (0: in this process)"};
  const long long seed = cli::parse_int(args.get("seed").value_or("0"), "--seed");
  if (seed < 0) throw UsageError{"--seed must be >= 0"};
  const std::string projector = args.get("projector").value_or("ipopt");
  cli::require_projector(projector);
  const int stop_after = cli::parse_stop_after(args.get("stop-after"), projector);
  if (args.get("gpus") && projector != "gpu" && projector != "auto")
    throw UsageError{"--gpus splits the GPU projector over GPUs: it goes with --projector gpu or auto"};
  const int gpus = cli::parse_gpus(args.get("gpus"));
  const std::string out = args.require("out");
  const auto report = args.get("report");
  ProjectionOptions opt;
  if (auto k = args.get("max-iter")) {
    opt.max_iter = int(cli::parse_int(*k, "--max-iter"));
    if (opt.max_iter < 0) throw UsageError{"--max-iter must be >= 0"};
  }
  if (auto b = args.get("time-budget-ms")) {
    opt.time_budget_ms = cli::parse_double(*b, "--time-budget-ms");
    if (opt.time_budget_ms < 0) throw UsageError{"--time-budget-ms must be >= 0 (0: no budget)"};
  }
  if (auto h = args.get("hessian")) {
    if (*h == "lbfgs") opt.hessian = HessianMode::kLimitedMemory;
    else if (*h == "objective") opt.hessian = HessianMode::kObjectiveOnly;
    else if (*h == "fd") opt.hessian = HessianMode::kFiniteDifference;
    else throw UsageError{"--hessian must be lbfgs, fd or objective, got '" + *h + "'"};
  }
  if (auto m = args.get("mu-strategy")) {
    if (*m != "adaptive" && *m != "monotone") throw UsageError{"--mu-strategy must be adaptive or monotone"};
    opt.mu_strategy = *m;
  }
  if (auto l = args.get("linear-solver")) {
    if (*l != "dense" && *l != "mumps") throw cli::UsageError{"--linear-solver must be dense or mumps, got '" + *l + "'"};
    opt.linear_solver = *l;
  }
  if (auto h = args.get("lbfgs-history")) {
    opt.limited_memory_max_history = int(cli::parse_int(*h, "--lbfgs-history"));
    if (opt.limited_memory_max_history < 1) throw UsageError{"--lbfgs-history must be >= 1"};
  }
  const cli::SeedRanking ranking = cli::parse_seed_ranking(args, n);
  cli::check_seed_ranking(ranking);
  if (seeder == "rand-data" && !args.get("data")) throw UsageError{"--seeder rand-data needs --data D.npz"};
  if (seeder == "rand" && args.get("data")) throw UsageError{"--data is only for --seeder rand-data"};
  check_parent_dir(out, "--out");
  if (report) check_parent_dir(*report, "--report");

  const Scene scene = load_scene(scene_path);
  const TaskSpec& task = task_spec(scene.task);
  const auto problem_ptr = task.make_problem(scene);
  const Problem& problem = *problem_ptr;
  const int dim = problem.num_variables();
  std::vector<std::vector<double>> seeds;
  const int drawn = int(ranking.draws(n));
  if (seeder == "rand") {
    seeds = rand_seeds(problem, task.reference_point(problem), std::uint64_t(seed), drawn);
  } else {
    cli::check_pool_task(*args.get("data"), scene.task);
    const auto sols = load_solutions(*args.get("data"));
    seeds = rand_data_seeds(sols, dim, std::uint64_t(seed), drawn);
  }
  seeds = cli::ranked_seeds(ranking, problem, std::move(seeds), n);  // --rank-from: the best n of the drawn

  PoolStats stats;
  std::map<std::string, int> paths;
  const auto results = cli::run_projector(projector, problem, seeds, opt, int(workers), &stats, &paths, stop_after, gpus);

  // --- summary
  const size_t N = results.size();
  std::vector<double> ms, ms_feasible, iters;
  std::map<std::string, int> by_status;
  size_t n_feasible = 0;
  double max_violation = 0;
  for (const auto& r : results) {
    ms.push_back(r.wall_ms);
    iters.push_back(r.iterations);
    ++by_status[r.status_name()];
    if (r.feasible) {
      ++n_feasible;
      ms_feasible.push_back(r.wall_ms);
      max_violation = std::max(max_violation, r.max_violation);
    }
  }
  const double rate = double(n_feasible) / double(N);
  json statuses = json::object();
  for (const auto& [k, v] : by_status) statuses[k] = v;
  json summary = {{"scene", scene_path},
                  {"seeder", seeder},
                  {"rank_from", ranking.from},
                  {"seed", seed},
                  {"n_seeds", N},
                  {"n_feasible", n_feasible},
                  {"success_rate", rate},
                  {"median_ms", percentile(ms, 0.5)},
                  {"p95_ms", percentile(ms, 0.95)},
                  {"max_ms", percentile(ms, 1.0)},
                  {"median_ms_feasible", percentile(ms_feasible, 0.5)},
                  {"median_iterations", percentile(iters, 0.5)},
                  {"p95_iterations", percentile(iters, 0.95)},
                  {"max_iterations", percentile(iters, 1.0)},
                  {"max_violation", max_violation},
                  {"feasibility_tolerance", opt.feasibility_tolerance},
                  {"workers", stats.workers},
                  {"workers_crashed", stats.crashed},
                  {"watchdog_killed", stats.watchdog_killed},
                  {"stop_after", stop_after},
                  {"cancelled", stats.cancelled},
                  {"first_feasible_ms", stats.first_feasible_ms},
                  {"wall_s", stats.wall_ms / 1000},
                  {"projections_per_s", stats.wall_ms > 0 ? 1000.0 * double(N) / stats.wall_ms : 0.0},
                  {"status_counts", statuses},
                  {"projector", projector},
                  {"gpus", gpus},
                  {"path_counts", paths},
                  {"options",
                   {{"tol", opt.tol},
                    {"constr_viol_tol", opt.constr_viol_tol},
                    {"max_iter", opt.max_iter},
                    {"time_budget_ms", opt.time_budget_ms},
                    {"linear_solver", opt.linear_solver},
                    {"mu_strategy", opt.mu_strategy},
                    {"lbfgs_history", opt.limited_memory_max_history},
                    {"hessian", opt.hessian == HessianMode::kLimitedMemory ? "lbfgs" : opt.hessian == HessianMode::kFiniteDifference ? "fd" : "objective"}}}};

  std::printf("dgcs solve: %zu %s seeds (seed %lld) on %s, %d worker process%s\n", N, seeder.c_str(), seed,
              scene_path.c_str(), stats.workers, stats.workers == 1 ? "" : "es");
  std::printf("  feasible:   %zu / %zu (%.1f %%), tolerance %.0e\n", n_feasible, N, 100 * rate, opt.feasibility_tolerance);
  std::printf("  time per projection [ms]: median %.2f, p95 %.2f, max %.2f\n", percentile(ms, 0.5),
              percentile(ms, 0.95), percentile(ms, 1.0));
  std::printf("  iterations: median %.0f, p95 %.0f, max %.0f\n", percentile(iters, 0.5), percentile(iters, 0.95),
              percentile(iters, 1.0));
  if (n_feasible)
    std::printf("  max constraint violation of the kept samples: %.3g\n", max_violation);
  else
    std::printf("  max constraint violation of the kept samples: - (none kept)\n");
  std::printf("  projector %s, paths:", projector.c_str());
  for (const auto& [k, v] : paths) std::printf(" %s %d;", k.c_str(), v);
  std::printf("\n  status:");
  for (const auto& [k, v] : by_status) std::printf(" %s %d;", k.c_str(), v);
  std::printf("\n  wall %.2f s, %.1f projections/s", stats.wall_ms / 1000, summary["projections_per_s"].get<double>());
  if (stats.crashed || stats.watchdog_killed)
    std::printf(", %d worker crash(es), %d killed by the watchdog", stats.crashed, stats.watchdog_killed);
  std::printf("\n");
  std::printf("  %s\n",
              cli::first_feasible_line(stats.first_feasible_ms, "the projection's start", stop_after, stats.cancelled).c_str());

  // --- files
  cli::save_projection_npz(out, problem, scene, seeds, results, summary);
  std::printf("  wrote %s\n", out.c_str());
  if (report) {
    write_file_atomic(*report, summary.dump(2) + "\n");
    std::printf("  wrote %s\n", report->c_str());
  }
  return 0;
}

const bool registered = dgcs::cli::register_command(
    {"solve", "project Rand / Rand Data seeds onto a scene's constraint manifold with Ipopt (parallel)",
     "dgcs solve F.json --out S.npz [--seeder rand|rand-data] [--data D.npz] [--n N] [--workers W]\n"
     "       [--report R.json] [--seed S] [--max-iter K] [--time-budget-ms B] [--hessian lbfgs|fd|objective]\n"
     "       [--mu-strategy adaptive|monotone] [--linear-solver dense|mumps] [--lbfgs-history H]\n"
     "       [--projector ipopt|batched|gpu|auto] [--stop-after K] [--gpus N|all] [--rank-from N [--min-distance D]]\n"
     "  defaults: --seeder rand, --n 100, --workers = online CPUs (0: in this process), --seed 0,\n"
     "  --max-iter 150, --time-budget-ms 1000 (0: none), --hessian lbfgs, --mu-strategy adaptive, --linear-solver dense, --lbfgs-history 2,\n"
     "  --projector ipopt (batched: the batched projector on W threads; gpu: the batched projector on the GPU, then Ipopt on what it\n"
     "  leaves; auto: the same on the GPU where one is present, else batched on W threads, then Ipopt). --stop-after K (ipopt, gpu,\n"
     "  auto): return once K seeds projected feasibly, the unfinished ones Cancelled (the first solution fast; gpu and auto: Ipopt\n"
     "  does not run when the batched half certified K). docs/solve-format.md.\n"
     "  --gpus N|all (with --projector gpu or auto): the seeds split over N GPUs (default 1; docs/multi-gpu.md).\n"
     "  --rank-from N: N seeds drawn, the --n projected are those of least squared violation (the analytic term), in that order,\n"
     "  seeds within --min-distance D (default 0.05: RMS over components, in units of their bound range) of a chosen one last.",
     run_solve});

}  // namespace
