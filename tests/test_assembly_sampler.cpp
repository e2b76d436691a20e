// The Assembly scene distribution (scenes/src/assembly_sampler.cpp): deterministic, every scene
// inside the documented ranges (sizes, positions on the table, clearances), two mobile Pandas
// at the long sides, scenes that round-trip through JSON (the scene format's assembly rules) and
// build an AssemblyProblem, and golden values that catch a change of the draws' order.
#include <gtest/gtest.h>

#include <cmath>

#include "dgcs/io/scene_json.h"
#include "dgcs/math/philox.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/scenes/assembly_sampler.h"

using namespace dgcs;
using D = AssemblyDistribution;

namespace {

double yaw_of(const Quatd& q) { return 2 * std::atan2(q.z, q.w); }

// The footprint's corners inside the table by `inset`.
bool on_table(const Box& b, double inset) {
  const double yaw = yaw_of(b.pose.quat_wxyz), c = std::cos(yaw), s = std::sin(yaw);
  for (double ex : {-b.size.x / 2, b.size.x / 2})
    for (double ey : {-b.size.y / 2, b.size.y / 2}) {
      const double x = b.pose.position.x + c * ex - s * ey, y = b.pose.position.y + s * ex + c * ey;
      if (std::fabs(x) > 0.4 - inset + 1e-12 || std::fabs(y) > 0.8 - inset + 1e-12) return false;
    }
  return true;
}
double circle_gap(const Box& a, const Box& b) {
  const double dx = a.pose.position.x - b.pose.position.x, dy = a.pose.position.y - b.pose.position.y;
  return std::sqrt(dx * dx + dy * dy) - std::hypot(a.size.x, a.size.y) / 2 - std::hypot(b.size.x, b.size.y) / 2;
}

}  // namespace

TEST(AssemblySampler, SameSeedSameScene) {
  for (std::uint64_t seed : {0ull, 1ull, 12345ull}) {
    const Scene a = sample_assembly_scene(seed), b = sample_assembly_scene(seed);
    ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
    for (int o = 0; o < 2; ++o) {
      EXPECT_EQ(a.objects[o].pose.position.x, b.objects[o].pose.position.x);
      EXPECT_EQ(a.objects[o].size.x, b.objects[o].size.x);
    }
    for (size_t i = 0; i < a.obstacles.size(); ++i) EXPECT_EQ(a.obstacles[i].pose.position.y, b.obstacles[i].pose.position.y);
    EXPECT_EQ(a.robots[1].base.position.y, b.robots[1].base.position.y);
  }
  EXPECT_NE(sample_assembly_scene(1).objects[0].pose.position.x, sample_assembly_scene(2).objects[0].pose.position.x);
}

TEST(AssemblySampler, ScenesAreInsideTheDocumentedRanges) {
  int counts[3] = {0, 0, 0};
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    const Scene s = sample_assembly_scene(seed);
    ASSERT_EQ(s.task, "assembly");
    EXPECT_EQ(s.seed, seed);
    EXPECT_TRUE(s.goals.empty());
    ASSERT_EQ(s.robots.size(), 2u);
    for (int a = 0; a < 2; ++a) {
      const auto& r = s.robots[a];
      EXPECT_EQ(r.name, a == 0 ? "robot_a" : "robot_b");
      EXPECT_EQ(r.model, "panda");
      EXPECT_TRUE(r.mobile);
      EXPECT_EQ(r.base.position.x, a == 0 ? -D::kBaseX : D::kBaseX);
      EXPECT_LE(std::fabs(r.base.position.y), D::kBaseYRange);
      EXPECT_EQ(r.base.position.z, 0.0);
      EXPECT_NEAR(std::cos(yaw_of(r.base.quat_wxyz)), a == 0 ? 1.0 : -1.0, 1e-12);
      // the nominal base's disc is off the table
      EXPECT_GE(std::fabs(r.base.position.x) - 0.4, 0.25);
    }
    ASSERT_EQ(s.objects.size(), 2u);
    for (int o = 0; o < 2; ++o) {
      const Box& b = s.objects[o];
      EXPECT_EQ(b.name, o == 0 ? "object_1" : "object_2");
      EXPECT_GE(b.size.x, D::kLongMin);
      EXPECT_LE(b.size.x, D::kLongMax);
      for (double side : {b.size.y, b.size.z}) {
        EXPECT_GE(side, D::kShortMin);
        EXPECT_LE(side, D::kShortMax);
        EXPECT_LE(side, 0.08 - 0.005);  // fits the gripper
      }
      EXPECT_DOUBLE_EQ(b.pose.position.z, b.size.z / 2);  // upright on the table
      EXPECT_TRUE(on_table(b, D::kObjectEdgeInset)) << "seed " << seed;
      const double x = (o == 0 ? -1 : 1) * b.pose.position.x;
      EXPECT_GE(x, D::kObjectXMin);
      EXPECT_LE(x, D::kObjectXMax);
      EXPECT_LE(std::fabs(b.pose.position.y - s.robots[o].base.position.y), D::kObjectYRange);
    }
    EXPECT_GE(circle_gap(s.objects[0], s.objects[1]), D::kClearObject - 1e-12);
    const int n = int(s.obstacles.size());
    ASSERT_GE(n, D::kObstaclesMin);
    ASSERT_LE(n, D::kObstaclesMax);
    ++counts[n - D::kObstaclesMin];
    for (int i = 0; i < n; ++i) {
      const Box& b = s.obstacles[i];
      EXPECT_EQ(b.name, "obstacle_" + std::to_string(i));
      EXPECT_TRUE(on_table(b, 0.0));
      EXPECT_GE(b.size.z, D::kObstacleHeightMin);
      EXPECT_LE(b.size.z, D::kObstacleHeightMax);
      for (const Box& o : s.objects) EXPECT_GE(circle_gap(b, o), D::kClearObject - 1e-12);
      for (int j = 0; j < i; ++j) EXPECT_GE(circle_gap(b, s.obstacles[j]), D::kClearObstacle - 1e-12);
    }
  }
  for (int c : counts) EXPECT_GT(c, 60);  // 3, 4 and 5 obstacles all occur
}

TEST(AssemblySampler, GoldenValues) {
  // Changing the order or the kind of the draws changes every scene: update these only on purpose.
  const Scene s = sample_assembly_scene(42);
  EXPECT_EQ(s.obstacles.size(), 4u);
  EXPECT_NEAR(s.robots[0].base.position.y, 0.012492980965419509, 1e-12);
  EXPECT_NEAR(s.objects[0].size.x, 0.14804604416999054, 1e-12);
  EXPECT_NEAR(s.objects[1].pose.position.x, 0.21516231816845771, 1e-12);
  EXPECT_NEAR(s.obstacles.back().pose.position.y, -0.22467397511962328, 1e-12);
}

TEST(AssemblySampler, ScenesRoundTripThroughJsonAndBuildAProblem) {
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const Scene s = sample_assembly_scene(seed);
    const Scene r = parse_scene_json(scene_to_json(s));
    EXPECT_EQ(scene_to_json(r), scene_to_json(s));
    EXPECT_EQ(r.task, "assembly");
    const AssemblyProblem P(r);
    EXPECT_EQ(P.num_variables(), 62);
    EXPECT_EQ(P.num_constraints(), 81 + 6 * int(r.obstacles.size()));
  }
}
