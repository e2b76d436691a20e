// `dgcs dataset generate ...` and `dgcs dataset inspect DIR [--json]`: datasets of diverse
// solutions in checksummed shards, resumable, optionally over MPI ranks (docs/dataset-format.md).
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "dgcs/dataset/dataset.h"
#include "dgcs/dataset/dataset_reader.h"
#include "dgcs/io/npy.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/error.h"
#include "dgcs/scenes/task.h"
#include "device_option.h"
#include "projector_choice.h"

namespace {

using dgcs::cli::Args;
using dgcs::cli::UsageError;
using nlohmann::json;

long long int_option(const Args& a, const std::string& name, long long def, long long lo, long long hi) {
  const auto v = a.get(name);
  if (!v) return def;
  const long long n = dgcs::cli::parse_int(*v, "--" + name);
  if (n < lo || n > hi) throw UsageError{"--" + name + " must be in " + std::to_string(lo) + " .. " + std::to_string(hi)};
  return n;
}

int run_generate(const std::vector<std::string>& argv) {
  Args a(argv, {"task", "problems", "solutions", "out", "workers", "seed", "test-problems", "test-solutions",
                "shard-size", "max-attempts", "max-iter", "watchdog-ms", "progress", "difficulty", "progress-every",
                "projector", "part", "gpus"},
         {"quiet", "rounds"});
  a.expect_positional(0, "no positional arguments");
  dgcs::DatasetSpec spec;
  dgcs::DatasetRun run;
  spec.task = a.get("task").value_or("pick-place");
  spec.problems = int_option(a, "problems", 4000, 0, (1ll << 31) - 1);
  spec.solutions = int_option(a, "solutions", 1, 1, (1ll << 30) - 1);
  spec.test_problems = int_option(a, "test-problems", 30, 0, (1ll << 31) - 1);
  spec.test_solutions = int_option(a, "test-solutions", 1000, 1, (1ll << 30) - 1);
  spec.seed = std::uint64_t(int_option(a, "seed", 0, 0, (1ll << 32) - 1));
  spec.shard_size = int(int_option(a, "shard-size", 64, 1, 1 << 20));
  spec.max_attempts = int_option(a, "max-attempts", 0, 0, (1ll << 30) - 1);
  spec.max_iter = int(int_option(a, "max-iter", 300, 1, 100000));
  spec.difficulty = a.get("difficulty").value_or(dgcs::difficulty_name(dgcs::kDefaultDifficulty));
  spec.projector = a.get("projector").value_or("ipopt");
  try {
    dgcs::require_dataset_projector(spec.projector);
  } catch (const dgcs::Error& e) {
    throw UsageError{std::string("--projector: ") + e.what()};
  }
  try {
    (void)dgcs::parse_difficulty(spec.difficulty);
  } catch (const dgcs::Error& e) {
    throw UsageError{std::string("--difficulty: ") + e.what()};
  }
  run.out = a.require("out");
  if (auto e = a.get("progress-every")) {
    run.progress_every_s = dgcs::cli::parse_double(*e, "--progress-every");
    if (!(run.progress_every_s >= 0)) throw UsageError{"--progress-every must be >= 0 (seconds)"};
  }
  run.workers = int(int_option(a, "workers", -1, -1, 4096));
  if (auto w = a.get("watchdog-ms")) run.watchdog_ms = dgcs::cli::parse_double(*w, "--watchdog-ms");
  const std::string progress = a.get("progress").value_or("auto");
  if (progress == "auto") run.progress = -1;
  else if (progress == "bar") run.progress = 1;
  else if (progress == "log") run.progress = 0;
  else throw UsageError{"--progress must be auto, bar or log"};
  run.quiet = a.flag("quiet");
  if (auto p = a.get("part")) {
    const std::size_t slash = p->find('/');
    if (slash == std::string::npos) throw UsageError{"--part must be R/K (part R of K, R in 0 .. K - 1), got '" + *p + "'"};
    const long long r = dgcs::cli::parse_int(p->substr(0, slash), "--part's R");
    const long long k = dgcs::cli::parse_int(p->substr(slash + 1), "--part's K");
    if (k < 1 || k > 1000000 || r < 0 || r >= k)
      throw UsageError{"--part must be R/K with K in 1 .. 1e6 and R in 0 .. K - 1, got '" + *p + "'"};
    run.part = int(r), run.parts = int(k);
  }
  run.shard_rounds = a.flag("rounds");
  if (run.shard_rounds && spec.projector != "batched" && spec.projector != "gpu")
    throw UsageError{"--rounds goes with --projector batched or gpu"};
  if (a.get("gpus") && spec.projector != "gpu") throw UsageError{"--gpus goes with --projector gpu"};
  if (spec.projector == "gpu") {
    const int gpus = dgcs::cli::parse_gpus(a.get("gpus"));
    run.gpu_projector = dgcs::cli::gpu_dataset_projector(gpus, run.workers);
  }
  const auto s = dgcs::generate_dataset(spec, run);
  if (run.parts > 1 && !run.quiet) {
    std::fprintf(stderr, "dgcs dataset generate: part %d/%d of %s: %d of its shards made (%d already done); %s\n", run.part, run.parts,
                 run.out.c_str(), s.shards_made, s.shards_done_before,
                 s.shards_missing ? (std::to_string(s.shards_missing) + " shards of other parts not in this folder yet: copy their " +
                                     "train/ and test/ files into this folder and run once here without --part to check every shard and complete it").c_str()
                                  : "every shard is here: the dataset is complete");
    return 0;
  }
  if (!run.quiet)
    std::fprintf(stderr,
                 "dgcs dataset generate: %s: %d shards (%d already done, %d made, %d regenerated), %lld instances, "
                 "%lld solutions, %lld attempts (success %.1f %%), %.1f s, %d rank%s\n",
                 run.out.c_str(), s.shards_total, s.shards_done_before, s.shards_made, s.shards_regenerated, s.instances,
                 s.solutions, s.attempts, s.attempts ? 100.0 * double(s.solutions) / double(s.attempts) : 0.0, s.wall_s,
                 s.ranks, s.ranks == 1 ? "" : "s");
  return 0;
}

int run_inspect(const std::vector<std::string>& argv) {
  Args a(argv, {}, {"json"});
  a.expect_positional(1, "one dataset folder");
  const json j = json::parse(dgcs::inspect_dataset_json(a.positional()[0]));
  if (a.flag("json")) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("dataset %s (dgcs %s): checksums ok\n", a.positional()[0].c_str(), j.value("dgcs_version", "").c_str());
  std::printf("  spec: %s\n", j.at("spec").dump().c_str());
  for (const char* split : {"train", "test"}) {
    const json& s = j.at(split);
    std::printf("  %s: %lld instances in %lld shards, %lld solutions, %lld attempts (success %.1f %%)\n", split,
                s.at("instances").get<long long>(), s.at("shards").get<long long>(), s.at("solutions").get<long long>(),
                s.at("attempts").get<long long>(), 100 * s.at("success_rate").get<double>());
    const json& d = s.at("solutions_per_instance");
    std::printf("    solutions per instance: min %lld, median %lld, max %lld; %lld instance(s) short of the target\n",
                d.at("min").get<long long>(), d.at("median").get<long long>(), d.at("max").get<long long>(),
                s.at("instances_short").get<long long>());
    std::printf("    modes reached per instance (mean): %.2f\n", s.at("mean_modes_per_instance").get<double>());
    std::printf("    max violation (re-evaluated): %.3g\n", s.at("max_violation").get<double>());
    std::printf("    per-mode counts:\n");
    for (auto it = s.at("mode_counts").begin(); it != s.at("mode_counts").end(); ++it)
      std::printf("      %-36s %lld\n", it.key().c_str(), it.value().get<long long>());
  }
  const json& t = j.at("time");
  std::printf("  time: %.1f s wall in shards; summed over the parallel processes: projection %.1f s, seed sampling %.1f s\n",
              t.at("shards_wall_s").get<double>(), t.at("projection_s").get<double>(), t.at("seed_sampling_s").get<double>());
  return 0;
}

// `dgcs dataset pool DIR --out P.npz [--rows K]`: the train split's solutions, thinned to K evenly
// spread rows (thin_rows), as "x" (K x dim, float64) with "task" (its name as bytes): a Rand Data
// pool for `dgcs solve --seeder rand-data --data` and `dgcs sample --data`; models/<task>-pool.npz
// is the one `dgcs sample` uses by default.
int run_pool(const std::vector<std::string>& argv) {
  Args a(argv, {"out", "rows"});
  a.expect_positional(1, "one dataset folder");
  const std::string out = a.require("out");
  const long long k = dgcs::cli::parse_int(a.get("rows").value_or("2000"), "--rows");
  if (k < 1 || k > 100000000) throw UsageError{"--rows must be in 1 .. 1e8"};
  const dgcs::DatasetSplitRows train = dgcs::read_dataset_split(a.positional()[0], "train");
  if (train.x.empty()) throw dgcs::Error(a.positional()[0] + ": the train split has no solutions");
  const auto rows = dgcs::thin_rows(train.x, std::size_t(k));
  std::vector<double> flat;
  for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  const std::vector<std::uint8_t> task(train.task.begin(), train.task.end());
  dgcs::save_npz(out, {{"x", dgcs::NpyDtype::kFloat64, {rows.size(), std::size_t(train.dim)}, flat.data()},
                       {"task", dgcs::NpyDtype::kUInt8, {task.size()}, task.data()}});
  std::printf("dgcs dataset pool: %zu of %zu %s solutions (%d values each) from %s -> %s\n", rows.size(), train.x.size(),
              train.task.c_str(), train.dim, a.positional()[0].c_str(), out.c_str());
  return 0;
}

int run_dataset(const std::vector<std::string>& argv) {
  if (argv.empty()) throw UsageError{"dataset needs a subcommand: generate, inspect or pool"};
  const std::vector<std::string> rest(argv.begin() + 1, argv.end());
  if (argv[0] == "generate") return run_generate(rest);
  if (argv[0] == "inspect") return run_inspect(rest);
  if (argv[0] == "pool") return run_pool(rest);
  throw UsageError{"unknown dataset subcommand '" + argv[0] + "' (generate, inspect or pool)"};
}

const bool registered = dgcs::cli::register_command(
    {"dataset", "make (resumably, in checksummed shards, optionally over MPI) or inspect a dataset of diverse solutions",
     "dgcs dataset generate --out DIR [--task pick-place|handover|assembly] [--problems N] [--solutions K] [--test-problems M]\n"
     "       [--test-solutions R] [--seed S] [--workers W] [--shard-size B] [--max-attempts A] [--max-iter I]\n"
     "       [--watchdog-ms T] [--progress auto|bar|log] [--progress-every SECONDS] [--difficulty hard|easy]\n"
     "       [--projector ipopt|batched|hybrid|gpu] [--gpus N|all] [--rounds] [--part R/K] [--quiet]\n"
     "   or: dgcs dataset inspect DIR [--json]\n"
     "   or: dgcs dataset pool DIR --out P.npz [--rows K]   (the train split's solutions, K = 2000 evenly spread: a Rand Data pool)\n"
     "  defaults: --problems 4000, --solutions 1, --test-problems 30, --test-solutions 1000, --seed 0,\n"
     "  --workers = online CPUs, --shard-size 64, --max-attempts 0 (4 K + 16; 8 K + 32 with --projector batched or gpu),\n"
     "  --max-iter 300, --watchdog-ms 60000,\n"
     "  --difficulty hard (the scene preset: docs/scene-format.md), --progress-every 5 (log lines: projections done,\n"
     "  to go, rate, ETA), --projector ipopt (the Ipopt pool; batched: the batched projector on the workers' threads,\n"
     "  ~100x faster on the CPU, its own iteration limits; hybrid: batched, then Ipopt on what it leaves; part of the\n"
     "  dataset's identity; gpu: the batched projector's thread kernel on the GPU, a shard's instances in rounds of\n"
     "  one call each, --gpus N|all splitting each call over N GPUs (the same bytes for any N), --workers host threads\n"
     "  certify). --rounds: with batched, a shard's instances in rounds too, on --workers threads of one process\n"
     "  (the same bytes as without).\n"
     "  Run again with the same arguments to resume; `mpirun -np K dgcs dataset generate ...` splits the shards;\n"
     "  --part R/K (no MPI: machines or jobs of their own) makes part R's shards; copy the other parts' train/ and\n"
     "  test/ files into one part's folder and run once there without --part to check them and complete the dataset.\n"
     "  docs/dataset-format.md.",
     run_dataset});

}  // namespace
