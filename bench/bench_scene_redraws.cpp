// How often the hard preset redraws an instance (docs/scene-format.md, "Difficulty presets"):
// for the scene seeds of a dataset's split (seed S: S * 2^32 + i for train, + 2^31 for test),
// TaskSpec::sample_scene(seed, kHard) with its report: draws refused because the dataset sequence
// found no solution in kSolvableAttempts seeds, and the projections the checks cost. A plain
// program, not a Google Benchmark.
//   bench_scene_redraws --task T [--n 100] [--seed S] [--split train|test] [--difficulty hard]
//                       [--json OUT.json]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/scenes/task.h"

namespace {

int run(int argc, char** argv) {
  std::string task_name = "handover", split = "train", json_out, difficulty = "hard";
  long long n = 100;
  unsigned long long seed = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--task") task_name = v;
    else if (a == "--n") n = std::atoll(v.c_str());
    else if (a == "--seed") seed = std::strtoull(v.c_str(), nullptr, 10);
    else if (a == "--split") split = v;
    else if (a == "--difficulty") difficulty = v;
    else if (a == "--json") json_out = v;
    else throw dgcs::Error("unknown option " + a);
  }
  if (argc % 2 == 0) throw dgcs::Error("every option needs a value");
  if (split != "train" && split != "test") throw dgcs::Error("--split must be train or test");
  if (n < 1 || n >= (1ll << 31)) throw dgcs::Error("--n must be in 1 .. 2^31 - 1");
  const dgcs::TaskSpec& task = dgcs::task_spec(task_name);
  const dgcs::Difficulty d = dgcs::parse_difficulty(difficulty);
  std::map<int, int> hist;
  long long redraws = 0, attempts = 0, redrawn_instances = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (long long i = 0; i < n; ++i) {
    const std::uint64_t s = (std::uint64_t(seed) << 32) + (split == "test" ? (1ull << 31) : 0ull) + std::uint64_t(i);
    dgcs::SampleReport r;
    (void)task.sample_scene(s, d, &r);
    ++hist[r.redraws];
    redraws += r.redraws;
    redrawn_instances += r.redraws > 0;
    attempts += r.attempts;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json h = nlohmann::json::object();
  for (const auto& [k, c] : hist) h[std::to_string(k)] = c;
  const nlohmann::json report = {{"task", task_name},
                                 {"difficulty", difficulty},
                                 {"split", split},
                                 {"dataset_seed", seed},
                                 {"instances", n},
                                 {"instances_redrawn", redrawn_instances},
                                 {"redraws_total", redraws},
                                 {"redraws_per_instance", double(redraws) / double(n)},
                                 {"histogram_redraws", h},
                                 {"check_projections_total", attempts},
                                 {"check_projections_per_instance", double(attempts) / double(n)},
                                 {"solvable_attempts_per_draw", dgcs::TaskSpec::kSolvableAttempts},
                                 {"wall_s", wall}};
  std::printf("%s\n", report.dump(2).c_str());
  if (!json_out.empty()) dgcs::write_file_atomic(json_out, report.dump(2) + "\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_scene_redraws: %s\n", e.what());
    return 1;
  }
}
