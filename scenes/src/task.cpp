// The preset-independent part of TaskSpec::sample_scene: the difficulty names, and the kHard
// solvability check (the task's dataset sequence, in this process) with its redraws.
#include "dgcs/scenes/task.h"

#include <algorithm>

#include "dgcs/error.h"
#include "dgcs/projection/pool.h"

namespace dgcs {

namespace {
// Seed j of a solvability check: PhiloxStream(scene seed, kCheckStream + j); the round robin over
// the modes starts at the mode PhiloxStream(scene seed, kCheckStartStream) draws.
constexpr std::uint64_t kCheckStream = 0x5017AB1E00000000ull;
constexpr std::uint64_t kCheckStartStream = 0x5017AB1D00000000ull;
}  // namespace

const std::vector<std::string>& difficulty_names() {
  static const std::vector<std::string> names = {"easy", "hard"};
  return names;
}

std::string difficulty_name(Difficulty d) { return d == Difficulty::kEasy ? "easy" : "hard"; }

Difficulty parse_difficulty(const std::string& name) {
  if (name == "easy") return Difficulty::kEasy;
  if (name == "hard") return Difficulty::kHard;
  throw Error("unknown difficulty '" + name + "' (known: easy, hard; default hard)");
}

bool TaskSpec::dataset_sequence_solves(const Scene& scene, int attempts, long long* used) const {
  const auto problem = make_problem(scene);
  const std::vector<int> m = modes(*problem);
  if (used) *used = 0;
  if (m.empty()) return false;
  const long long start = (long long)PhiloxStream(scene.seed, kCheckStartStream).below(std::uint32_t(m.size()));
  ProjectionOptions opt;
  opt.time_budget_ms = 0;  // reproducible: no wall-clock cut
  opt.max_iter = kSolvableMaxIter;
  opt.stall_iterations = 0;  // no early stop: the kHard distribution stays what it was calibrated as
  PoolOptions pool;
  pool.workers = 0;  // in this process, one solve after the other
  for (int j = 0; j < attempts; ++j) {
    PhiloxStream rng(scene.seed, kCheckStream + std::uint64_t(j));
    const std::vector<double> seed = mode_seed(*problem, m[size_t((j + start) % (long long)m.size())], rng);
    const auto r = project_all(*problem, {seed}, opt, pool);
    if (used) ++*used;
    if (r.at(0).feasible) return true;
  }
  return false;
}

Scene TaskSpec::sample_scene(std::uint64_t seed, Difficulty difficulty, SampleReport* report) const {
  if (report) *report = SampleReport{};
  if (difficulty == Difficulty::kEasy) return draw_scene(seed, difficulty, 0);
  for (int draw = 0; draw <= kMaxRedraws; ++draw) {
    Scene s = draw_scene(seed, difficulty, draw);
    long long used = 0;
    const bool ok = dataset_sequence_solves(s, kSolvableAttempts, &used);
    if (report) report->attempts += used;
    if (ok) return s;
    if (report) ++report->redraws;
  }
  throw Error(name() + " (seed " + std::to_string(seed) + ", difficulty " + difficulty_name(difficulty) +
              "): no solvable instance in " + std::to_string(kMaxRedraws + 1) + " draws");
}

}  // namespace dgcs
