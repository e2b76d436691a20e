// The canonical object frames (scenes/include/dgcs/scenes/object_frames.h): a pick-place scene's
// object turned by pi about its z is the same box, so a solution re-expressed for the turned frame
// must give the canonical scene's constraints the values the original gives the scene's (each
// block's rows as a sorted set: a symmetric sphere set may list its spheres in another order), and
// turning back must restore its bits. Control: a solution with only p turned (t left in the old
// frame) violates the canonical scene's grasp rows. Errors: other tasks, bad quaternions, sizes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/object_frames.h"
#include "dgcs/scenes/task.h"

namespace dgcs {
namespace {

// Each block's phi rows, sorted.
std::vector<std::vector<double>> block_rows(const Problem& p, const std::vector<double>& x) {
  std::vector<double> f(std::size_t(p.num_constraints()));
  p.evaluate(x.data(), f.data(), nullptr);
  std::vector<std::vector<double>> out;
  for (const auto& b : p.blocks()) {
    std::vector<double> r(f.begin() + b.row, f.begin() + b.row + b.rows);
    std::sort(r.begin(), r.end());
    out.push_back(r);
  }
  return out;
}

double yaw_of(const Quatd& q) { return std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z)); }

TEST(ObjectFrames, TurnedSolutionsSatisfyTheCanonicalSceneAlikeAndTurnBackToTheirBits) {
  const TaskSpec& task = task_spec("pick-place");
  int turned_scenes = 0, checked = 0, unturned_scenes = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const Scene scene = task.sample_scene(seed, Difficulty::kEasy);
    Scene canon = scene;
    const ObjectTurns turns = to_canonical_object_frames(canon);
    ASSERT_EQ(turns.turned.size(), 1u);
    const double yaw = yaw_of(scene.objects[0].pose.quat_wxyz), yaw_c = yaw_of(canon.objects[0].pose.quat_wxyz);
    EXPECT_EQ(bool(turns.turned[0]), !(yaw > -M_PI / 2 && yaw <= M_PI / 2)) << "seed " << seed << " yaw " << yaw;
    EXPECT_GT(yaw_c, -M_PI / 2 - 1e-12) << "seed " << seed;
    EXPECT_LE(yaw_c, M_PI / 2 + 1e-12) << "seed " << seed;
    // the same box: every corner of the canonical pose is a corner of the scene's
    EXPECT_NEAR(std::cos(yaw_c - yaw) * std::cos(yaw_c - yaw), 1.0, 1e-12);
    Scene again = canon;
    EXPECT_FALSE(to_canonical_object_frames(again).any()) << "canonical twice, seed " << seed;
    if (!turns.any()) {
      ++unturned_scenes;
      std::vector<double> x(28, 0.25), y = x;
      solution_to_turned_frames("pick-place", turns, y.data(), 28);
      EXPECT_EQ(x, y);
      continue;
    }
    ++turned_scenes;
    const auto P = task.make_problem(scene);
    const auto Pc = task.make_problem(canon);
    BatchedOptions o;
    o.threads = 2;
    const auto res = project_batched(*P, rand_seeds(*P, task.reference_point(*P), seed, 16), o);
    for (const auto& r : res) {
      if (!r.feasible) continue;
      ++checked;
      std::vector<double> xc = r.x;
      solution_to_turned_frames("pick-place", turns, xc.data(), 28);
      const auto a = block_rows(*P, r.x), b = block_rows(*Pc, xc);
      ASSERT_EQ(a.size(), b.size());
      for (std::size_t k = 0; k < a.size(); ++k) {
        ASSERT_EQ(a[k].size(), b[k].size());
        for (std::size_t i = 0; i < a[k].size(); ++i)
          EXPECT_NEAR(a[k][i], b[k][i], 1e-9) << P->blocks()[k].name << " row " << i << " seed " << seed;
      }
      EXPECT_LE(check_violation(*Pc, xc.data()).max_violation(), kFeasibilityTolerance);
      std::vector<double> back = xc;
      solution_from_turned_frames("pick-place", turns, back.data(), 28);
      EXPECT_EQ(back, r.x) << "the round trip changed bits, seed " << seed;
      // float rows too (the networks' seeds)
      std::vector<float> xf(r.x.begin(), r.x.end()), xf0 = xf;
      solution_to_turned_frames("pick-place", turns, xf.data(), 28);
      solution_from_turned_frames("pick-place", turns, xf.data(), 28);
      EXPECT_EQ(xf, xf0);
      // control: only p turned, t left in the scene's frame, breaks the pick
      std::vector<double> half = r.x;
      for (int i = 0; i < 7; ++i) half[std::size_t(i)] = xc[std::size_t(i)];
      EXPECT_GT(check_violation(*Pc, half.data()).max_violation(), 1e-3) << "seed " << seed;
    }
  }
  // the sampler draws the yaw from [-pi, pi): about half the scenes are turned
  EXPECT_GE(turned_scenes, 2);
  EXPECT_GE(unturned_scenes, 2);
  EXPECT_GE(checked, 10) << "too few certified solutions to compare";
}

TEST(ObjectFrames, ErrorsNameWhatIsWrong) {
  Scene ho = task_spec("handover").sample_scene(1, Difficulty::kEasy);
  EXPECT_FALSE(canonical_object_frames_built("handover"));
  try {
    to_canonical_object_frames(ho);
    ADD_FAILURE() << "handover has no canonical frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("handover"), std::string::npos) << e.what();
  }
  Scene pp = task_spec("pick-place").sample_scene(1, Difficulty::kEasy);
  pp.objects[0].pose.quat_wxyz = Quatd{2, 0, 0, 0};
  try {
    to_canonical_object_frames(pp);
    ADD_FAILURE() << "a non-unit quaternion";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0]"), std::string::npos) << e.what();
  }
  ObjectTurns t;
  t.turned = {1};
  std::vector<double> x(27, 0.0);
  EXPECT_THROW(solution_to_turned_frames("pick-place", t, x.data(), 27), Error);
}

}  // namespace
}  // namespace dgcs
