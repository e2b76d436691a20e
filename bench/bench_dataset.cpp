// Dataset generation throughput (docs/dataset-format.md): a plain program, not a Google Benchmark
// (one measurement is a whole small generation).
//   bench_dataset [--problems N] [--solutions K] [--workers W] [--seed S] [--json OUT.json]
// Reports instances per hour, solutions per hour, the cost per solution (solver CPU time per kept
// solution, and wall time x workers per kept solution) and where the time goes (projection,
// seed sampling, encoding + writing + checksums, the rest).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "dgcs/dataset/dataset.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/projection/pool.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using nlohmann::json;
  dgcs::DatasetSpec spec;
  spec.problems = 16;
  spec.solutions = 1;
  spec.test_problems = 0;
  spec.shard_size = 8;
  dgcs::DatasetRun run;
  run.workers = dgcs::online_cpus();
  run.quiet = true;
  std::string json_out;
  bool shard_size_given = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--problems") spec.problems = std::atoll(v.c_str());
    else if (a == "--solutions") spec.solutions = std::atoll(v.c_str());
    else if (a == "--workers") run.workers = std::atoi(v.c_str());
    else if (a == "--seed") spec.seed = std::strtoull(v.c_str(), nullptr, 10);
    else if (a == "--shard-size") { spec.shard_size = std::atoi(v.c_str()); shard_size_given = true; }
    else if (a == "--json") json_out = v;
    else { std::fprintf(stderr, "unknown option %s\n", a.c_str()); return 2; }
  }
  // A shard with fewer instances than workers projects each instance's seeds in parallel and
  // drops what it does not need: with few solutions an instance that wastes most solves
  // (measured on 16 CPUs: 13.7 k instead of 215 k instances/h). Keep shards >= workers unless asked.
  if (!shard_size_given && spec.shard_size < run.workers) spec.shard_size = run.workers;
  const fs::path dir = fs::temp_directory_path() / ("bench_dataset_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  run.out = dir.string();
  const auto t0 = std::chrono::steady_clock::now();
  const auto s = dgcs::generate_dataset(spec, run);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  double proj_ms = 0, seed_ms = 0, encode_ms = 0, shard_ms = 0, solve_ms = 0, inst_ms = 0;
  long long projected = 0;
  const json m = json::parse(dgcs::read_file((dir / "manifest.json").string()));
  for (const auto& r : m.at("shards")) {
    char name[64];
    std::snprintf(name, sizeof name, "shard-%05d.stats.json", r.at("shard").get<int>());
    const json st = json::parse(dgcs::read_file((dir / r.at("split").get<std::string>() / name).string()));
    shard_ms += st.at("wall_ms").get<double>();
    encode_ms += st.at("encode_ms").get<double>();
    for (const auto& in : st.at("instances")) {
      proj_ms += in.at("projection_ms").get<double>();
      seed_ms += in.at("seed_ms").get<double>();
      solve_ms += in.at("solve_ms_sum").get<double>();
      inst_ms += in.at("wall_ms").get<double>();
      projected += in.at("projected").get<long long>();
    }
  }
  const double sol = double(std::max<long long>(1, s.solutions));
  // inst_ms sums the instances' own wall times (they run W at once): CPU-ish seconds of work.
  json out = {{"problems", spec.problems},
              {"solutions_per_instance", spec.solutions},
              {"workers", run.workers},
              {"wall_s", wall},
              {"instances_per_hour", 3600.0 * double(s.instances) / wall},
              {"solutions_per_hour", 3600.0 * double(s.solutions) / wall},
              {"success_rate", s.attempts ? double(s.solutions) / double(s.attempts) : 0.0},
              {"attempts", s.attempts},
              {"projected_incl_dropped", projected},
              {"solver_s_per_solution", solve_ms / 1000 / sol},
              {"worker_wall_s_per_solution", wall * run.workers / sol},
              {"time_split_of_instance_work",
               {{"projection", inst_ms > 0 ? proj_ms / inst_ms : 0.0},
                {"seed_sampling", inst_ms > 0 ? seed_ms / inst_ms : 0.0},
                {"rest (scene, problem, mode classification)", inst_ms > 0 ? 1 - (proj_ms + seed_ms) / inst_ms : 0.0}}},
              {"shard_wall_s", shard_ms / 1000},
              {"encode_s (npz + npy encoding)", encode_ms / 1000},
              {"overhead_outside_shards_s (manifest, verify, checksums)", wall - shard_ms / 1000}};
  std::printf("%s\n", out.dump(2).c_str());
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, out.dump(2) + "\n");
  fs::remove_all(dir);
  return 0;
}
