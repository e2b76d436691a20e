// The Pick-and-Place instance distribution (docs/scene-format.md): determinism, golden values,
// and every documented property over many seeds. The numbers of the specification are written
// out here on purpose (not taken from PickPlaceDistribution), so that a change there is caught.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/scenes/pick_place_sampler.h"

namespace {

using dgcs::Scene;

constexpr double kPi = 3.141592653589793;
constexpr double kEps = 1e-12;

struct Polar {
  double r, a;
};
// Polar coordinates around the robot base (-0.35, 0), angle from +x.
Polar polar(const dgcs::Vec3d& p) { return {std::sqrt((p.x + 0.35) * (p.x + 0.35) + p.y * p.y), std::atan2(p.y, p.x + 0.35)}; }

// The footprint corners of a box (or goal region) from its quaternion, as the renderer and
// the constraints see it.
std::vector<dgcs::Vec3d> corners(const dgcs::PoseWxyz& pose, double sx, double sy) {
  const dgcs::Posed X = pose.to_pose();
  std::vector<dgcs::Vec3d> c;
  for (double ex : {-0.5, 0.5})
    for (double ey : {-0.5, 0.5}) c.push_back(X * dgcs::Vec3d{ex * sx, ey * sy, 0});
  return c;
}

bool on_table(const std::vector<dgcs::Vec3d>& pts) {
  for (const auto& p : pts)
    if (std::fabs(p.x) > 0.4 + kEps || std::fabs(p.y) > 0.8 + kEps) return false;
  return true;
}

double dist_xy(const dgcs::Vec3d& a, const dgcs::Vec3d& b) { return std::hypot(a.x - b.x, a.y - b.y); }

// A yaw-only unit quaternion: rotation about z.
void expect_yaw_only(const dgcs::Quatd& q, const std::string& what) {
  EXPECT_EQ(q.x, 0.0) << what;
  EXPECT_EQ(q.y, 0.0) << what;
  EXPECT_NEAR(dgcs::norm2(q), 1.0, 1e-15) << what;
}

TEST(PickPlaceSampler, SameSeedGivesTheSameScene) {
  for (std::uint64_t seed : {0ull, 1ull, 2ull, 12345ull, 0xFFFFFFFFFFFFFFFFull}) {
    EXPECT_EQ(dgcs::scene_to_json(dgcs::sample_pick_place_scene(seed)),
              dgcs::scene_to_json(dgcs::sample_pick_place_scene(seed)))
        << seed;
  }
}

TEST(PickPlaceSampler, DifferentSeedsGiveDifferentScenes) {
  std::set<std::string> texts;
  std::set<double> object_x;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    Scene s = dgcs::sample_pick_place_scene(seed);
    object_x.insert(s.objects[0].pose.position.x);
    s.seed = 0;  // differ in content, not only in the recorded seed
    texts.insert(dgcs::scene_to_json(s));
  }
  EXPECT_EQ(texts.size(), 200u);
  EXPECT_EQ(object_x.size(), 200u);
  // Seeds that differ only in the high 32 bits give different scenes too.
  EXPECT_NE(dgcs::sample_pick_place_scene(1).objects[0].pose.position.x,
            dgcs::sample_pick_place_scene(1 + (1ull << 32)).objects[0].pose.position.x);
}

// Golden values: a change of the distribution or of the order of the draws changes them. If that
// is intended, document the new distribution and record the new values here.
TEST(PickPlaceSampler, GoldenValuesForSeed1) {
  const Scene s = dgcs::sample_pick_place_scene(1);
  const dgcs::Box& o = s.objects.at(0);
  // Sizes are pure arithmetic on the uniforms: exact on every machine.
  EXPECT_EQ(o.size.x, 0.036655004186996208);
  EXPECT_EQ(o.size.y, 0.0461671697177631);
  EXPECT_EQ(o.size.z, 0.13646829363227811);
  // Positions go through cos/sin of the C library: equal to the last bits or nearly so.
  EXPECT_NEAR(o.pose.position.x, 0.050500657567488338, 1e-15);
  EXPECT_NEAR(o.pose.position.y, 0.43878632171668813, 1e-15);
  EXPECT_EQ(o.pose.position.z, 0.13646829363227811 / 2);
  EXPECT_NEAR(o.pose.quat_wxyz.w, 0.7812898271682287, 1e-15);
  EXPECT_NEAR(o.pose.quat_wxyz.z, 0.62416841153925706, 1e-15);
  EXPECT_EQ(s.obstacles.size(), 3u);
  EXPECT_EQ(s.goals.at(0).size[0], 0.15773162741380914);
  EXPECT_NEAR(s.goals.at(0).pose.position.x, 0.083725312641781069, 1e-15);
  EXPECT_NEAR(s.goals.at(0).pose.position.y, -0.16128901950041452, 1e-15);
}

TEST(PickPlaceSampler, FixedPartsOfTheScene) {
  const Scene s = dgcs::sample_pick_place_scene(42);
  EXPECT_EQ(s.version, 2);  // scene-format version 2 (the easy preset keeps the version-1 draws)
  EXPECT_EQ(s.difficulty, "easy");
  EXPECT_EQ(s.task, "pick-place");
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.table.name, "table");
  EXPECT_EQ(s.table.size.x, 0.8);
  EXPECT_EQ(s.table.size.y, 1.6);
  EXPECT_EQ(s.table.size.z, 0.05);
  EXPECT_EQ(s.table.pose.position.x, 0.0);
  EXPECT_EQ(s.table.pose.position.y, 0.0);
  EXPECT_EQ(s.table.pose.position.z, -0.025);
  EXPECT_EQ(s.table.pose.quat_wxyz.w, 1.0);
  ASSERT_EQ(s.robots.size(), 1u);
  EXPECT_EQ(s.robots[0].name, "panda");
  EXPECT_EQ(s.robots[0].model, "panda");
  EXPECT_FALSE(s.robots[0].mobile);
  EXPECT_EQ(s.robots[0].base.position.x, -0.35);
  EXPECT_EQ(s.robots[0].base.position.y, 0.0);
  EXPECT_EQ(s.robots[0].base.position.z, 0.0);
  EXPECT_EQ(s.robots[0].base.quat_wxyz.w, 1.0);
  EXPECT_EQ(s.robots[0].base.quat_wxyz.z, 0.0);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].name, "object");
  ASSERT_EQ(s.goals.size(), 1u);
  for (size_t i = 0; i < s.obstacles.size(); ++i) EXPECT_EQ(s.obstacles[i].name, "obstacle_" + std::to_string(i));
}

// Every property that docs/scene-format.md promises of a sampled scene.
void expect_distribution_properties(const Scene& s) {
  // A valid scene file, for the loader too.
  ASSERT_NO_THROW((void)dgcs::parse_scene_json(dgcs::scene_to_json(s)));

  // Object: graspable sizes, centre in the reach zone, resting on the table, yaw only.
  const dgcs::Box& o = s.objects.at(0);
  EXPECT_GE(o.size.x, 0.03);
  EXPECT_LE(o.size.x, 0.07);
  EXPECT_GE(o.size.y, 0.03);
  EXPECT_LE(o.size.y, 0.07);
  EXPECT_GE(o.size.z, 0.04);
  EXPECT_LE(o.size.z, 0.14);
  const Polar po = polar(o.pose.position);
  EXPECT_GE(po.r, 0.35 - kEps);
  EXPECT_LE(po.r, 0.70 + kEps);
  EXPECT_LE(std::fabs(po.a), 70 * kPi / 180 + kEps);
  EXPECT_EQ(o.pose.position.z, o.size.z / 2);
  expect_yaw_only(o.pose.quat_wxyz, "object");
  EXPECT_TRUE(on_table(corners(o.pose, o.size.x, o.size.y)));
  const double ro = std::hypot(o.size.x, o.size.y) / 2;

  // Goal region: sides, centre in the reach zone, on the table top, far enough from the object.
  const dgcs::GoalRegion& g = s.goals.at(0);
  EXPECT_GE(g.size[0], 0.10);
  EXPECT_LE(g.size[0], 0.20);
  EXPECT_GE(g.size[1], 0.10);
  EXPECT_LE(g.size[1], 0.20);
  const Polar pg = polar(g.pose.position);
  EXPECT_GE(pg.r, 0.35 - kEps);
  EXPECT_LE(pg.r, 0.70 + kEps);
  EXPECT_LE(std::fabs(pg.a), 70 * kPi / 180 + kEps);
  EXPECT_EQ(g.pose.position.z, 0.0);
  expect_yaw_only(g.pose.quat_wxyz, "goal");
  EXPECT_GE(dist_xy(g.pose.position, o.pose.position), 0.25 - kEps);
  EXPECT_TRUE(on_table(corners(g.pose, g.size[0], g.size[1])));
  const double rg = std::hypot(g.size[0], g.size[1]) / 2;

  // Obstacles: 3-5, sizes, centres, on the table, clear of the object, the goal and each other.
  const size_t n = s.obstacles.size();
  EXPECT_GE(n, 3u);
  EXPECT_LE(n, 5u);
  for (size_t i = 0; i < n; ++i) {
    SCOPED_TRACE("obstacle " + std::to_string(i));
    const dgcs::Box& b = s.obstacles[i];
    EXPECT_GE(b.size.x, 0.04);
    EXPECT_LE(b.size.x, 0.12);
    EXPECT_GE(b.size.y, 0.04);
    EXPECT_LE(b.size.y, 0.12);
    EXPECT_GE(b.size.z, 0.05);
    EXPECT_LE(b.size.z, 0.25);
    const Polar pb = polar(b.pose.position);
    EXPECT_GE(pb.r, 0.25 - kEps);
    EXPECT_LE(pb.r, 0.75 + kEps);
    EXPECT_LE(std::fabs(pb.a), 80 * kPi / 180 + kEps);
    EXPECT_EQ(b.pose.position.z, b.size.z / 2);
    expect_yaw_only(b.pose.quat_wxyz, "obstacle");
    EXPECT_TRUE(on_table(corners(b.pose, b.size.x, b.size.y)));
    const double rb = std::hypot(b.size.x, b.size.y) / 2;
    EXPECT_GE(dist_xy(b.pose.position, o.pose.position) - rb - ro, 0.05 - kEps);
    EXPECT_GE(dist_xy(b.pose.position, g.pose.position) - rb - rg, 0.03 - kEps);
    for (size_t j = 0; j < i; ++j) {
      const dgcs::Box& c = s.obstacles[j];
      EXPECT_GE(dist_xy(b.pose.position, c.pose.position) - rb - std::hypot(c.size.x, c.size.y) / 2, 0.01 - kEps);
    }
  }
}

TEST(PickPlaceSampler, DistributionPropertiesHoldOver200Seeds) {
  int count_of[6] = {0, 0, 0, 0, 0, 0};
  std::vector<std::uint64_t> seeds;
  for (std::uint64_t s = 0; s < 200; ++s) seeds.push_back(s);
  for (std::uint64_t s : {0xFFFFFFFFull, 0x100000000ull, 0xDEADBEEFCAFEF00Dull, 0xFFFFFFFFFFFFFFFFull}) seeds.push_back(s);
  for (std::uint64_t seed : seeds) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene s = dgcs::sample_pick_place_scene(seed);
    expect_distribution_properties(s);
    if (s.obstacles.size() >= 3 && s.obstacles.size() <= 5) ++count_of[s.obstacles.size()];
  }
  // Every count of obstacles occurs, roughly a third of the time each.
  for (int k = 3; k <= 5; ++k) {
    EXPECT_GT(count_of[k], 40) << k << " obstacles";
  }
}

// The fresh-stream fallback (never reached with the real limit of 1000 rejections): with a
// limit of 2 it runs often, and the scenes stay deterministic and keep every property.
TEST(PickPlaceSampler, FreshStreamFallbackIsDeterministicAndKeepsTheProperties) {
  int differ = 0, refused = 0;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Scene s;
    try {
      s = dgcs::detail::sample_pick_place_scene(seed, 2);
    } catch (const dgcs::Error& e) {
      ++refused;  // more than 64 fresh streams: refused, not an endless loop
      EXPECT_NE(std::string(e.what()).find("fresh streams"), std::string::npos) << e.what();
      continue;
    }
    expect_distribution_properties(s);
    EXPECT_EQ(dgcs::scene_to_json(s), dgcs::scene_to_json(dgcs::detail::sample_pick_place_scene(seed, 2)));
    differ += dgcs::scene_to_json(s) != dgcs::scene_to_json(dgcs::sample_pick_place_scene(seed));
  }
  EXPECT_GT(differ, 20) << "the fallback was hardly exercised";
  EXPECT_LT(refused, 5);
  // With the limit of 1000 the default sampler is the same function.
  EXPECT_EQ(dgcs::scene_to_json(dgcs::detail::sample_pick_place_scene(9, 1000)),
            dgcs::scene_to_json(dgcs::sample_pick_place_scene(9)));
}

// The uniforms cover their intervals: over many seeds the extremes are approached.
TEST(PickPlaceSampler, DrawsSpanTheirIntervals) {
  double min_sx = 1, max_sx = 0, min_a = 1, max_a = -1;
  for (std::uint64_t seed = 0; seed < 400; ++seed) {
    const Scene s = dgcs::sample_pick_place_scene(seed);
    min_sx = std::min(min_sx, s.objects[0].size.x);
    max_sx = std::max(max_sx, s.objects[0].size.x);
    const double a = polar(s.objects[0].pose.position).a;
    min_a = std::min(min_a, a);
    max_a = std::max(max_a, a);
  }
  EXPECT_LT(min_sx, 0.032);
  EXPECT_GT(max_sx, 0.068);
  EXPECT_LT(min_a, -60 * kPi / 180);
  EXPECT_GT(max_a, 60 * kPi / 180);
}

}  // namespace
