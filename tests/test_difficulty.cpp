// Difficulty presets (docs/scene-format.md, "Difficulty presets"): kEasy is the version-1
// distribution bit for bit; kHard scenes are deterministic, record their preset, pass the scene
// loader's geometry rules, have the documented shape (obstacle heights, goals that just fit); every
// preset's instances are solvable by the dataset sequence (the contract: checked here with seeds
// of other streams than sample_scene's own check, and the solution re-checked with
// check_violation); a draw refused by the solvability check is redrawn and counted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/projection/pool.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/pick_place_sampler.h"
#include "dgcs/scenes/scene_picture.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"

using namespace dgcs;

namespace {

Scene easy_free_sampler(const std::string& task, std::uint64_t seed) {
  if (task == "pick-place") return sample_pick_place_scene(seed);
  if (task == "handover") return sample_handover_scene(seed);
  return sample_assembly_scene(seed);
}

class Presets : public ::testing::TestWithParam<std::string> {};

TEST_P(Presets, EasyIsTheVersionOneSamplerBitForBit) {
  const TaskSpec& task = task_spec(GetParam());
  for (std::uint64_t seed : {0ull, 1ull, 2ull, 99ull, 123456789ull}) {
    const Scene s = task.sample_scene(seed, Difficulty::kEasy);
    EXPECT_EQ(s.difficulty, "easy");
    EXPECT_EQ(scene_to_json(s), scene_to_json(easy_free_sampler(GetParam(), seed)));
  }
}

TEST_P(Presets, DefaultIsHard) {
  EXPECT_EQ(kDefaultDifficulty, Difficulty::kHard);
  const TaskSpec& task = task_spec(GetParam());
  EXPECT_EQ(scene_to_json(task.sample_scene(5)), scene_to_json(task.sample_scene(5, Difficulty::kHard)));
  EXPECT_EQ(task.sample_scene(5).difficulty, "hard");
}

// Every preset's random scenes pass the loader (geometry included): 200 draws each (the hard
// geometry unchecked for solvability, which does not change it).
TEST_P(Presets, RandomScenesOfEveryPresetPassValidation) {
  const TaskSpec& task = task_spec(GetParam());
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    for (const Scene& s : {task.draw_scene(seed, Difficulty::kEasy, 0), task.draw_scene(seed, Difficulty::kHard, 0),
                           task.draw_scene(seed, Difficulty::kHard, 3)}) {
      const std::string text = scene_to_json(s);
      Scene back;
      ASSERT_NO_THROW(back = parse_scene_json(text)) << GetParam() << " seed " << seed << " " << s.difficulty;
      EXPECT_EQ(scene_to_json(back), text);
      ASSERT_NO_THROW((void)task.make_problem(s)) << GetParam() << " seed " << seed;
    }
  }
}

TEST_P(Presets, HardGeometryHasTheDocumentedShape) {
  const TaskSpec& task = task_spec(GetParam());
  int tall = 0, obstacles = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const Scene a = task.draw_scene(seed, Difficulty::kHard, 0), b = task.draw_scene(seed, Difficulty::kHard, 0);
    ASSERT_EQ(scene_to_json(a), scene_to_json(b)) << "not deterministic, seed " << seed;
    EXPECT_NE(scene_to_json(a), scene_to_json(task.draw_scene(seed, Difficulty::kHard, 1))) << "draws must differ";
    EXPECT_EQ(a.difficulty, "hard");
    EXPECT_EQ(a.seed, seed);
    EXPECT_GE(a.obstacles.size(), 3u);
    EXPECT_LE(a.obstacles.size(), 5u);
    for (const Box& o : a.obstacles) {
      EXPECT_LE(o.size.z, 0.40 + 1e-12);
      tall += o.size.z > 0.25;
      ++obstacles;
    }
    // goals just fit the object: every side the object's larger side + the preset's slack
    const double slack_lo = GetParam() == "pick-place" ? PickPlaceHardDistribution::kGoalSlackMin : HandoverHardDistribution::kGoalSlackMin;
    const double slack_hi = GetParam() == "pick-place" ? PickPlaceHardDistribution::kGoalSlackMax : HandoverHardDistribution::kGoalSlackMax;
    for (const GoalRegion& g : a.goals) {
      const double fit = std::max(a.objects[0].size.x, a.objects[0].size.y);
      for (double side : g.size) {
        EXPECT_GE(side, fit + slack_lo - 1e-12);
        EXPECT_LT(side, fit + slack_hi + 1e-12);
      }
    }
    // two-robot tasks: the sides are drawn per instance, robots on opposite long edges
    if (a.robots.size() == 2) {
      EXPECT_LT(a.robots[0].base.position.x * a.robots[1].base.position.x, 0);
    }
  }
  EXPECT_GT(tall, obstacles / 5) << "the clutter should hold tall obstacles";
  if (GetParam() != "pick-place") {
    int a_at_minus_x = 0;
    for (std::uint64_t seed = 0; seed < 200; ++seed) a_at_minus_x += task.draw_scene(seed, Difficulty::kHard, 0).robots[0].base.position.x < 0;
    EXPECT_GT(a_at_minus_x, 60);
    EXPECT_LT(a_at_minus_x, 140);
  }
}

// The contract: for a few seeds per task and preset, the instance is solvable by the dataset
// sequence. Seeds from streams of this test (not sample_scene's), 48 attempts; the solution
// re-checked with check_violation.
TEST_P(Presets, SampledInstancesOfEveryPresetAreSolvable) {
  const TaskSpec& task = task_spec(GetParam());
  for (Difficulty d : {Difficulty::kEasy, Difficulty::kHard}) {
    for (std::uint64_t seed : {11ull, 12ull, 13ull}) {
      const Scene scene = task.sample_scene(seed, d);
      const auto problem = task.make_problem(scene);
      const std::vector<int> modes = task.modes(*problem);
      ASSERT_FALSE(modes.empty());
      ProjectionOptions opt;
      opt.time_budget_ms = 0;
      opt.max_iter = 300;
      bool solved = false;
      for (int j = 0; j < 48 && !solved; ++j) {
        PhiloxStream rng(seed, 0x7E57C0DE00000000ull + std::uint64_t(j));
        const auto r = project_all(*problem, {task.mode_seed(*problem, modes[size_t(j) % modes.size()], rng)}, 0, opt);
        if (r[0].feasible) {
          solved = check_violation(*problem, r[0].x.data()).feasible(kFeasibilityTolerance * 10);
          EXPECT_TRUE(solved) << "the projection says feasible, check_violation does not";
        }
      }
      EXPECT_TRUE(solved) << GetParam() << " " << difficulty_name(d) << " seed " << seed << ": no solution in 48 attempts";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllTasks, Presets, ::testing::Values("pick-place", "handover", "assembly"));

// A TaskSpec that delegates to pick-place but whose first solvability check finds no mode: the
// draw is refused, the next one taken, and the report counts it.
class FirstDrawUnsolvable final : public TaskSpec {
 public:
  const TaskSpec& inner = task_spec("pick-place");
  mutable int modes_calls = 0;
  std::string name() const override { return "pick-place"; }
  std::string summary() const override { return inner.summary(); }
  using TaskSpec::sample_scene;
  Scene draw_scene(std::uint64_t seed, Difficulty d, int draw) const override { return inner.draw_scene(seed, d, draw); }
  std::unique_ptr<Problem> make_problem(const Scene& s) const override { return inner.make_problem(s); }
  std::vector<double> reference_point(const Problem& p) const override { return inner.reference_point(p); }
  int num_mode_codes() const override { return inner.num_mode_codes(); }
  std::vector<int> modes(const Problem& p) const override {
    return modes_calls++ == 0 ? std::vector<int>{} : inner.modes(p);
  }
  std::vector<double> mode_seed(const Problem& p, int c, PhiloxStream& r) const override { return inner.mode_seed(p, c, r); }
  int classify_mode(const Problem& p, const double* x) const override { return inner.classify_mode(p, x); }
  std::string label_of_mode(int c) const override { return inner.label_of_mode(c); }
  void draw_solution(ScenePicture& pic, const Problem& p, const double* x, Rgb c) const override {
    inner.draw_solution(pic, p, x, c);
  }
};

TEST(Presets, UnsolvableDrawIsRedrawnAndCounted) {
  FirstDrawUnsolvable task;
  SampleReport report;
  const Scene s = task.sample_scene(4, Difficulty::kHard, &report);
  EXPECT_EQ(report.redraws, 1);
  EXPECT_GE(report.attempts, 1);
  EXPECT_EQ(scene_to_json(s), scene_to_json(task.draw_scene(4, Difficulty::kHard, 1)));
  // easy: never checked, never redrawn
  SampleReport easy;
  task.modes_calls = 0;
  (void)task.sample_scene(4, Difficulty::kEasy, &easy);
  EXPECT_EQ(easy.redraws, 0);
  EXPECT_EQ(easy.attempts, 0);
}

TEST(Presets, Names) {
  EXPECT_EQ(parse_difficulty("easy"), Difficulty::kEasy);
  EXPECT_EQ(parse_difficulty("hard"), Difficulty::kHard);
  EXPECT_EQ(difficulty_name(Difficulty::kHard), "hard");
  try {
    parse_difficulty("paper");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown difficulty 'paper' (known: easy, hard"), std::string::npos) << e.what();
  }
}

}  // namespace
