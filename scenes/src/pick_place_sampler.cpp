// The Pick-and-Place instance distribution (docs/scene-format.md, "Pick-and-Place distribution").
// Every random number comes from one PhiloxStream and is used in plain double arithmetic in the
// documented order, so a seed gives the same scene everywhere. Changing the order of the draws
// changes every scene: the golden values in tests/test_pick_place_sampler.cpp catch that.
#include "dgcs/scenes/pick_place_sampler.h"

#include <cmath>
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "scene_sampling.h"

namespace dgcs {
namespace {

using D = PickPlaceDistribution;

using namespace scene_sampling;  // Circle, distance, ..., Draws, table_scene

}  // namespace

Scene sample_pick_place_scene(std::uint64_t seed) { return detail::sample_pick_place_scene(seed, D::kMaxRejections); }

Scene detail::sample_pick_place_scene(std::uint64_t seed, int max_rejections) {
  DGCS_CHECK(max_rejections >= 1, "sample_pick_place_scene: max_rejections must be >= 1");
  Scene scene = table_scene<D>("pick-place", seed);
  scene.difficulty = "easy";

  RobotPlacement robot;
  robot.name = "panda";
  robot.model = "panda";
  robot.base = pose_at(D::kBaseX, 0, 0, 0);
  robot.mobile = false;
  scene.robots.push_back(robot);

  auto rng = Draws::of<D>("sample_pick_place_scene", seed);

  // 1. The object: sizes, then its centre (r, a) and yaw. Always on the table (the reach zone
  //    keeps every footprint corner at least 0.0005 m inside the edges).
  Box object;
  object.name = "object";
  {
    const double sx = rng.uniform(D::kObjectSideMin, D::kObjectSideMax);
    const double sy = rng.uniform(D::kObjectSideMin, D::kObjectSideMax);
    const double sz = rng.uniform(D::kObjectHeightMin, D::kObjectHeightMax);
    const double r = rng.uniform(D::kReachRMin, D::kReachRMax);
    const double a = rng.uniform(-D::kReachAngle, D::kReachAngle);
    const double yaw = rng.uniform(-D::kPi, D::kPi);
    object.size = {sx, sy, sz};
    object.pose = pose_at(D::kBaseX + r * std::cos(a), r * std::sin(a), sz / 2, yaw);
  }
  scene.objects.push_back(object);
  const Circle object_circle{object.pose.position.x, object.pose.position.y, half_diagonal(object.size.x, object.size.y)};

  // 2. The goal region: sides, then (r, a, yaw) until its centre is kGoalObjectDistance from the
  //    object's centre and its four corners lie on the table.
  GoalRegion goal;
  for (bool placed = false; !placed;) {
    const double sx = rng.uniform(D::kGoalSideMin, D::kGoalSideMax);
    const double sy = rng.uniform(D::kGoalSideMin, D::kGoalSideMax);
    for (int attempt = 0; attempt < max_rejections && !placed; ++attempt) {
      const double r = rng.uniform(D::kReachRMin, D::kReachRMax);
      const double a = rng.uniform(-D::kReachAngle, D::kReachAngle);
      const double yaw = rng.uniform(-D::kPi, D::kPi);
      const double x = D::kBaseX + r * std::cos(a), y = r * std::sin(a);
      if (distance(x, y, object_circle.x, object_circle.y) >= D::kGoalObjectDistance &&
          footprint_on_table<D>(x, y, sx, sy, yaw)) {
        goal.pose = pose_at(x, y, 0, yaw);
        goal.size = {sx, sy};
        placed = true;
      }
    }
    if (!placed) rng.fresh_stream("the goal region");
  }
  scene.goals.push_back(goal);
  const Circle goal_circle{goal.pose.position.x, goal.pose.position.y, half_diagonal(goal.size[0], goal.size[1])};

  // 3. The number of obstacles, then each obstacle: (sizes, r, a, yaw) until it is accepted.
  const int n_obstacles = D::kObstaclesMin + int(rng.below(std::uint32_t(D::kObstaclesMax - D::kObstaclesMin + 1)));
  std::vector<Circle> obstacle_circles;
  for (int i = 0; i < n_obstacles; ++i) {
    Box box;
    box.name = "obstacle_" + std::to_string(i);
    for (bool placed = false; !placed;) {
      for (int attempt = 0; attempt < max_rejections && !placed; ++attempt) {
        const double sx = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sy = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sz = rng.uniform(D::kObstacleHeightMin, D::kObstacleHeightMax);
        const double r = rng.uniform(D::kObstacleRMin, D::kObstacleRMax);
        const double a = rng.uniform(-D::kObstacleAngle, D::kObstacleAngle);
        const double yaw = rng.uniform(-D::kPi, D::kPi);
        const Circle c{D::kBaseX + r * std::cos(a), r * std::sin(a), half_diagonal(sx, sy)};
        bool ok = footprint_on_table<D>(c.x, c.y, sx, sy, yaw) &&
                  distance(c.x, c.y, object_circle.x, object_circle.y) - c.r - object_circle.r >= D::kClearObject &&
                  distance(c.x, c.y, goal_circle.x, goal_circle.y) - c.r - goal_circle.r >= D::kClearGoal;
        for (const Circle& o : obstacle_circles)
          ok = ok && distance(c.x, c.y, o.x, o.y) - c.r - o.r >= D::kClearObstacle;
        if (ok) {
          box.size = {sx, sy, sz};
          box.pose = pose_at(c.x, c.y, sz / 2, yaw);
          obstacle_circles.push_back(c);
          placed = true;
        }
      }
      if (!placed) rng.fresh_stream(box.name.c_str());
    }
    scene.obstacles.push_back(box);
  }
  return scene;
}

// ---------------------------------------------------------------------------------------------
// kHard (docs/scene-format.md, "Difficulty presets")

Scene draw_hard_pick_place_scene(std::uint64_t seed, int draw) {
  using H = PickPlaceHardDistribution;
  DGCS_CHECK(draw >= 0, "draw_hard_pick_place_scene: draw must be >= 0");
  Scene scene = table_scene<H>("pick-place", seed);
  scene.difficulty = "hard";
  RobotPlacement robot;
  robot.name = "panda";
  robot.model = "panda";
  robot.base = pose_at(H::kBaseX, 0, 0, 0);
  robot.mobile = false;
  scene.robots.push_back(robot);
  Draws rng("draw_hard_pick_place_scene", seed, H::kStream + std::uint64_t(draw) * kStreamsPerDraw, H::kMaxFreshStreams);
  auto polar = [](double r, double a) { return std::pair<double, double>{H::kBaseX + r * std::cos(a), r * std::sin(a)}; };

  // 1. The object: sides, height, (r, a), yaw, until its footprint is on the table.
  const Box object = place_box(
      rng, "object", H::kMaxRejections,
      [&](Draws& g) {
        BoxDraw c;
        c.sx = g.uniform(H::kObjectSideMin, H::kObjectSideMax);
        c.sy = g.uniform(H::kObjectSideMin, H::kObjectSideMax);
        c.sz = g.uniform(H::kObjectHeightMin, H::kObjectHeightMax);
        const double r = g.uniform(H::kReachRMin, H::kReachRMax), a = g.uniform(-H::kReachAngle, H::kReachAngle);
        std::tie(c.x, c.y) = polar(r, a);
        c.yaw = g.uniform(-H::kPi, H::kPi);
        return c;
      },
      [&](const BoxDraw& c) { return footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw, 0.0005); });
  scene.objects.push_back(object);
  const Circle oc{object.pose.position.x, object.pose.position.y, half_diagonal(object.size.x, object.size.y)};

  // 2. The goal region: sides just above the object's larger side, then (r, a, yaw).
  GoalRegion goal;
  {
    const double fit = std::max(object.size.x, object.size.y);
    const Box g = place_box(
        rng, "the goal region", H::kMaxRejections,
        [&](Draws& d) {
          BoxDraw c;
          c.sx = fit + d.uniform(H::kGoalSlackMin, H::kGoalSlackMax);
          c.sy = fit + d.uniform(H::kGoalSlackMin, H::kGoalSlackMax);
          c.sz = 0;
          const double r = d.uniform(H::kGoalRMin, H::kGoalRMax), a = d.uniform(-H::kReachAngle, H::kReachAngle);
          std::tie(c.x, c.y) = polar(r, a);
          c.yaw = d.uniform(-H::kPi, H::kPi);
          return c;
        },
        [&](const BoxDraw& c) {
          return distance(c.x, c.y, oc.x, oc.y) >= H::kGoalObjectDistance && footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw);
        });
    goal.pose = pose_at(g.pose.position.x, g.pose.position.y, 0, 0);
    goal.pose.quat_wxyz = g.pose.quat_wxyz;
    goal.size = {g.size.x, g.size.y};
  }
  scene.goals.push_back(goal);
  const Circle gc{goal.pose.position.x, goal.pose.position.y, half_diagonal(goal.size[0], goal.size[1])};

  // 3. The obstacles: the count, then each (kind by index: next to the object, next to the goal,
  //    between the base and the object, next to the object, anywhere).
  const int n = H::kObstaclesMin + int(rng.below(std::uint32_t(H::kObstaclesMax - H::kObstaclesMin + 1)));
  std::vector<Circle> placed;
  for (int i = 0; i < n; ++i) {
    const Box box = place_box(
        rng, "obstacle_" + std::to_string(i), H::kMaxRejections,
        [&](Draws& g) {
          BoxDraw c;
          c.sx = g.uniform(H::kObstacleSideMin, H::kObstacleSideMax);
          c.sy = g.uniform(H::kObstacleSideMin, H::kObstacleSideMax);
          c.sz = g.uniform(H::kObstacleHeightMin, H::kObstacleHeightMax);
          const double rc = half_diagonal(c.sx, c.sy);
          if (i == 0 || i == 1 || i == 3) {
            const Circle& t = i == 1 ? gc : oc;
            const double d = t.r + rc + g.uniform(H::kNearGapMin, H::kNearGapMax), th = g.uniform(-H::kPi, H::kPi);
            c.x = t.x + d * std::cos(th);
            c.y = t.y + d * std::sin(th);
          } else if (i == 2) {
            const double f = g.uniform(H::kBetweenMin, H::kBetweenMax), l = g.uniform(-H::kBetweenLateral, H::kBetweenLateral);
            const double dx = oc.x - H::kBaseX, dy = oc.y, len = std::sqrt(dx * dx + dy * dy);
            c.x = H::kBaseX + f * dx - l * dy / len;
            c.y = f * dy + l * dx / len;
          } else {
            const double r = g.uniform(H::kObstacleRMin, H::kObstacleRMax), a = g.uniform(-H::kObstacleAngle, H::kObstacleAngle);
            std::tie(c.x, c.y) = polar(r, a);
          }
          c.yaw = g.uniform(-H::kPi, H::kPi);
          return c;
        },
        [&](const BoxDraw& c) {
          const Circle cc = c.circle();
          bool ok = footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw) && gap(cc, oc) >= H::kClearObject &&
                    gap(cc, gc) >= H::kClearGoal && distance(c.x, c.y, H::kBaseX, 0) - cc.r >= H::kBaseKeepOut;
          for (const Circle& o : placed) ok = ok && gap(cc, o) >= H::kClearObstacle;
          return ok;
        });
    placed.push_back({box.pose.position.x, box.pose.position.y, half_diagonal(box.size.x, box.size.y)});
    scene.obstacles.push_back(box);
  }
  return scene;
}

}  // namespace dgcs
