// The Assembly TaskSpec (scenes/src/assembly_task.cpp): mode codes and labels, the modes a
// scene admits, mode seeds inside their mode (classify_mode agrees) and within the bounds, the
// Rand reference point, the solution picture, and that mode seeds of a fixed scene project to
// feasible solutions. DISABLED_SeedSuccessRate and DISABLED_RandAndRandDataSuccessRate are the
// measuring harnesses of docs/assembly.md (run with --gtest_also_run_disabled_tests).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include "dgcs/error.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/assembly_task.h"
#include "dgcs/scenes/scene_picture.h"

using namespace dgcs;
namespace as = dgcs::assembly;

namespace {

void expect_in_bounds_and_unit(const Problem& P, const std::vector<double>& x, const std::string& what) {
  ASSERT_EQ(int(x.size()), P.num_variables());
  for (int i = 0; i < P.num_variables(); ++i) {
    EXPECT_TRUE(std::isfinite(x[i])) << what << " component " << i;
    EXPECT_GE(x[i], P.lower()[i] - 1e-12) << what << " component " << i;
    EXPECT_LE(x[i], P.upper()[i] + 1e-12) << what << " component " << i;
  }
  for (int v : {as::kP1, as::kP2, as::kTA, as::kTB}) {
    const double* q = &x[as::var_offset(v) + 3];
    EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-12) << what;
  }
}

}  // namespace

TEST(AssemblyTask, ModeCodesRoundTripAndLabels) {
  const TaskSpec& T = assembly_task();
  EXPECT_EQ(T.name(), "assembly");
  EXPECT_EQ(T.num_mode_codes(), kAssemblyModeCodes);
  std::set<std::string> labels;
  for (int c = 0; c < kAssemblyModeCodes; ++c) {
    const AssemblyMode m = assembly_mode_of_code(c);
    EXPECT_EQ(assembly_mode_code(m), c);
    EXPECT_NE(m.a.grasp_axis, m.a.approach_axis);
    EXPECT_NE(m.b.grasp_axis, m.b.approach_axis);
    labels.insert(T.mode_label(c));
  }
  EXPECT_EQ(labels.size(), size_t(kAssemblyModeCodes));
  EXPECT_EQ(T.mode_label(-1), "unknown(-1)");
  EXPECT_THROW(assembly_mode_of_code(kAssemblyModeCodes), Error);
  AssemblyMode m;
  m.a = {1, 2, -1};
  m.b = {1, 0, -1};
  EXPECT_EQ(m.label(), "a: grasp=y approach=-z, b: grasp=y approach=-x");
}

TEST(AssemblyTask, ModesOfTheSceneDistribution) {
  const TaskSpec& T = assembly_task();
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const auto P = T.make_problem(T.sample_scene(seed, Difficulty::kEasy));
    const auto codes = T.modes(*P);
    // A: grasp=y approach -z, +x, -x; B: grasp=y approach -z, -x (assembly_task.h)
    ASSERT_EQ(codes.size(), 6u) << "seed " << seed;
    std::set<int> distinct(codes.begin(), codes.end());
    EXPECT_EQ(distinct.size(), 6u);
    for (int c : codes) {
      const AssemblyMode m = assembly_mode_of_code(c);
      EXPECT_EQ(m.a.grasp_axis, 1);
      EXPECT_EQ(m.b.grasp_axis, 1);
      EXPECT_FALSE(m.b.approach_axis == 0 && m.b.approach_sign > 0);  // not through the contact
    }
  }
}

TEST(AssemblyTask, ModeSeedsAreInTheirModeAndInsideTheBounds) {
  const TaskSpec& T = assembly_task();
  const auto P = T.make_problem(T.sample_scene(3, Difficulty::kEasy));
  int i = 0;
  for (int c : T.modes(*P))
    for (int rep = 0; rep < 4; ++rep, ++i) {
      PhiloxStream rng(500 + i, 0);
      const auto x = T.mode_seed(*P, c, rng);
      expect_in_bounds_and_unit(*P, x, T.mode_label(c));
      EXPECT_EQ(T.classify_mode(*P, x.data()), c) << T.mode_label(c);
      // the T rows hold exactly on every seed (p_2 is built on the manifold)
      for (const auto& b : check_violation(*P, x.data()).blocks) {
        if (b.family.rfind("assembly_", 0) == 0) {
          EXPECT_LE(b.max_violation, 1e-12) << b.name;
        }
      }
      // deterministic
      PhiloxStream again(500 + i, 0);
      EXPECT_EQ(T.mode_seed(*P, c, again), x);
    }
}

TEST(AssemblyTask, ReferencePointAndRefusals) {
  const TaskSpec& T = assembly_task();
  const auto P = T.make_problem(T.sample_scene(5, Difficulty::kEasy));
  const auto x = T.reference_point(*P);
  expect_in_bounds_and_unit(*P, x, "reference");
  for (const auto& b : check_violation(*P, x.data()).blocks) {
    if (b.family.rfind("assembly_", 0) == 0 || b.family.rfind("grasp_", 0) == 0 || b.family == "quat_norm" ||
        b.family.rfind("base_", 0) == 0) {
      EXPECT_LE(b.max_violation, 1e-12) << b.name;
    }
  }
  auto scene = T.sample_scene(5, Difficulty::kEasy);
  scene.task = "pick-place";
  EXPECT_THROW(T.make_problem(scene), Error);
}

TEST(AssemblyTask, DrawsASolution) {
  const TaskSpec& T = assembly_task();
  const Scene scene = T.sample_scene(3, Difficulty::kEasy);
  const auto P = T.make_problem(scene);
  PhiloxStream rng(1, 0);
  const auto x = T.mode_seed(*P, T.modes(*P)[0], rng);
  ScenePicture before(scene), after(scene);
  T.draw_solution(after, *P, x.data(), Rgb{230, 140, 20});
  EXPECT_NE(before.rgb(), after.rgb());
}

TEST(AssemblyTask, ModeSeedsOfAFixedSceneProjectToFeasibleSolutions) {
  const TaskSpec& T = assembly_task();
  const auto P = T.make_problem(T.sample_scene(11, Difficulty::kEasy));
  ProjectionOptions opt;
  opt.time_budget_ms = 0;  // deterministic
  const auto codes = T.modes(*P);
  std::vector<std::vector<double>> seeds;
  for (int i = 0; i < 12; ++i) {
    PhiloxStream rng(900 + i, 0);
    seeds.push_back(T.mode_seed(*P, codes[i % codes.size()], rng));
  }
  const auto results = project_all(*P, seeds, 2, opt);
  int feasible = 0;
  std::set<int> modes;
  for (const auto& r : results) {
    if (!r.feasible) continue;
    ++feasible;
    EXPECT_LE(check_violation(*P, r.x.data()).max_violation(), kFeasibilityTolerance);
    modes.insert(T.classify_mode(*P, r.x.data()));
  }
  // ~80 % of mode seeds project to feasible solutions (docs/assembly.md); a threefold regression
  // (~3 of 12) must fail here
  RecordProperty("feasible_of_12", feasible);
  EXPECT_GE(feasible, 7) << feasible << " of " << seeds.size() << " mode seeds projected to feasible solutions";
  EXPECT_GE(modes.size(), 2u);
}

// The harness of docs/assembly.md: scenes x seeds, the fraction of mode seeds that project to
// feasible solutions, per mode. DGCS_ASM_SCENES / DGCS_ASM_SEEDS / DGCS_ASM_WORKERS override.
TEST(AssemblyTask, DISABLED_SeedSuccessRate) {
  auto env = [](const char* name, int def) {
    const char* v = std::getenv(name);
    return v ? std::atoi(v) : def;
  };
  const int n_scenes = env("DGCS_ASM_SCENES", 10), n_seeds = env("DGCS_ASM_SEEDS", 16), workers = env("DGCS_ASM_WORKERS", 2);
  const TaskSpec& T = assembly_task();
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  std::map<int, std::pair<int, int>> per_mode;
  std::map<std::string, int> blame;
  int total = 0, ok = 0, kept_mode = 0, drawn = 0;
  double ms = 0;
  const char* png = std::getenv("DGCS_ASM_PNG");  // a picture of scene 100's first solutions
  const int n_draw = std::min(4, env("DGCS_ASM_DRAW", 4));
  std::unique_ptr<ScenePicture> picture;
  if (png) picture = std::make_unique<ScenePicture>(T.sample_scene(100, Difficulty::kEasy));
  const Rgb solution_rgb[4] = {{230, 140, 20}, {120, 60, 200}, {200, 40, 140}, {90, 150, 30}};
  for (int s = 0; s < n_scenes; ++s) {
    const auto P = T.make_problem(T.sample_scene(100 + s, Difficulty::kEasy));
    const auto codes = T.modes(*P);
    std::vector<std::vector<double>> seeds;
    for (int i = 0; i < n_seeds; ++i) {
      PhiloxStream rng(7000 + i, s);
      seeds.push_back(T.mode_seed(*P, codes[i % codes.size()], rng));
    }
    std::fflush(stdout);  // the forked workers must not inherit unwritten output
    const auto results = project_all(*P, seeds, workers, opt);
    int scene_ok = 0;
    for (int i = 0; i < n_seeds; ++i) {
      const int c = codes[i % codes.size()];
      per_mode[c].second++;
      ms += results[i].wall_ms;
      if (results[i].feasible) {
        per_mode[c].first++;
        ++scene_ok;
        kept_mode += T.classify_mode(*P, results[i].x.data()) == c;
        if (png && s == 0 && drawn < n_draw) T.draw_solution(*picture, *P, results[i].x.data(), solution_rgb[drawn++]);
      } else {
        // the worst block of the failed projection
        double worst = 0;
        std::string fam = "bounds";
        for (const auto& b : check_violation(*P, results[i].x.data()).blocks)
          if (b.max_violation > worst) { worst = b.max_violation; fam = b.family; }
        blame[fam]++;
      }
    }
    std::printf("scene %d: %d / %d feasible\n", 100 + s, scene_ok, n_seeds);
    ok += scene_ok;
    total += n_seeds;
  }
  std::printf("total: %d / %d feasible (%.1f %%), %d of them still in the seed's mode, mean solve %.1f ms\n", ok,
              total, 100.0 * ok / total, kept_mode, ms / total);
  if (picture) picture->save_png(png);
  for (const auto& [c, v] : per_mode) std::printf("  %-50s %d / %d\n", T.mode_label(c).c_str(), v.first, v.second);
  for (const auto& [f, n] : blame) std::printf("  failed, worst block %s: %d\n", f.c_str(), n);
}

// For comparison (docs/assembly.md), the paper's baselines (section 6.4) on scenes 100-109:
// Rand (rand_seeds around the reference point, the default spreads) and Rand Data (solutions of
// other scenes, 200-209, found from mode seeds), 16 seeds a scene each.
TEST(AssemblyTask, DISABLED_RandAndRandDataSuccessRate) {
  const char* v = std::getenv("DGCS_ASM_SCENES");
  const int n_scenes = v ? std::atoi(v) : 10, n_seeds = 16;
  const TaskSpec& T = assembly_task();
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  std::vector<std::vector<double>> pool;
  for (int s = 0; s < n_scenes; ++s) {
    const auto P = T.make_problem(T.sample_scene(200 + s, Difficulty::kEasy));
    const auto codes = T.modes(*P);
    std::vector<std::vector<double>> seeds;
    for (int i = 0; i < n_seeds; ++i) {
      PhiloxStream rng(7000 + i, s);
      seeds.push_back(T.mode_seed(*P, codes[i % codes.size()], rng));
    }
    std::fflush(stdout);
    for (const auto& r : project_all(*P, seeds, 2, opt))
      if (r.feasible) pool.push_back(r.x);
  }
  std::printf("Rand Data pool: %zu solutions of scenes 200-%d\n", pool.size(), 199 + n_scenes);
  int ok[2] = {0, 0}, total = 0;
  double ms[2] = {0, 0};
  for (int s = 0; s < n_scenes; ++s) {
    const auto P = T.make_problem(T.sample_scene(100 + s, Difficulty::kEasy));
    const auto rand = rand_seeds(*P, T.reference_point(*P), std::uint64_t(s), n_seeds);
    const auto data = rand_data_seeds(pool, P->num_variables(), std::uint64_t(s), n_seeds);
    int scene_ok[2] = {0, 0};
    for (int k = 0; k < 2; ++k) {
      std::fflush(stdout);
      for (const auto& r : project_all(*P, k == 0 ? rand : data, 2, opt)) {
        scene_ok[k] += r.feasible;
        ms[k] += r.wall_ms;
      }
      ok[k] += scene_ok[k];
    }
    total += n_seeds;
    std::printf("scene %d: Rand %d / %d, Rand Data %d / %d\n", 100 + s, scene_ok[0], n_seeds, scene_ok[1], n_seeds);
  }
  std::printf("Rand total: %d / %d feasible (%.1f %%), mean solve %.1f ms\n", ok[0], total, 100.0 * ok[0] / total,
              ms[0] / total);
  std::printf("Rand Data total: %d / %d feasible (%.1f %%), mean solve %.1f ms\n", ok[1], total,
              100.0 * ok[1] / total, ms[1] / total);
}

TEST(AssemblyTask, DegenerateNominalPosesGiveFiniteSeeds) {
  // the handover seeds divided by zero vectors on such scenes; the assembly seeds use atan2 of
  // differences only (atan2(0, 0) = 0): both nominal bases on one spot and both objects on one
  // spot still give finite seeds and a finite reference
  Scene s = sample_assembly_scene(3);
  s.robots[1].base = s.robots[0].base;
  s.objects[1].pose.position.x = s.objects[0].pose.position.x;  // (each still on the table top)
  s.objects[1].pose.position.y = s.objects[0].pose.position.y;
  const AssemblyProblem P(s);
  const auto modes = assembly_modes(P);
  ASSERT_FALSE(modes.empty());
  for (size_t i = 0; i < modes.size(); ++i) {
    PhiloxStream rng(23, i);
    const auto x = sample_assembly_seed(P, modes[i], rng);
    for (int k = 0; k < P.num_variables(); ++k) ASSERT_TRUE(std::isfinite(x[k])) << modes[i].label() << " [" << k << "]";
  }
  for (double v : assembly_reference(P)) EXPECT_TRUE(std::isfinite(v));
}
