// The Handover instance distribution (docs/handover.md, "Scene distribution"). Every random
// number comes from one PhiloxStream and is used in plain double arithmetic in the documented
// order, so a seed gives the same scene everywhere; changing the order changes every scene
// (tests/test_handover_task.cpp, HandoverSampler.SameSeedSameSceneAndGoldenValues, has golden
// values).
#include "dgcs/scenes/handover_sampler.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "scene_sampling.h"

namespace dgcs {
namespace {

using D = HandoverDistribution;

using namespace scene_sampling;  // Circle, distance, ..., Draws, table_scene

}  // namespace

Scene sample_handover_scene(std::uint64_t seed) {
  Scene scene = table_scene<D>("handover", seed);
  scene.difficulty = "easy";

  auto rng = Draws::of<D>("sample_handover_scene", seed);
  // 1. The half of the table the object is in: side = +1 (y > 0) or -1.
  const double side = rng.below(2) == 0 ? 1.0 : -1.0;

  // 2. The object: sides, centre, yaw (always on the table for these ranges; checked anyway).
  Box object;
  object.name = "object";
  for (bool placed = false; !placed;) {
    for (int attempt = 0; attempt < D::kMaxRejections && !placed; ++attempt) {
      const double sx = rng.uniform(D::kObjectSideMin, D::kObjectSideMax);
      const double sy = rng.uniform(D::kObjectSideMin, D::kObjectSideMax);
      const double sz = rng.uniform(D::kObjectHeightMin, D::kObjectHeightMax);
      const double x = rng.uniform(D::kObjectXMin, D::kObjectXMax);
      const double y = side * rng.uniform(D::kObjectAbsYMin, D::kObjectAbsYMax);
      const double yaw = rng.uniform(-D::kPi, D::kPi);
      if (footprint_on_table<D>(x, y, sx, sy, yaw)) {
        object.size = {sx, sy, sz};
        object.pose = pose_at(x, y, sz / 2, yaw);
        placed = true;
      }
    }
    if (!placed) rng.fresh_stream("the object");
  }
  scene.objects.push_back(object);
  const Circle object_circle{object.pose.position.x, object.pose.position.y, half_diagonal(object.size.x, object.size.y)};

  // 3. The goal region in the other half: sides, centre, yaw.
  GoalRegion goal;
  for (bool placed = false; !placed;) {
    for (int attempt = 0; attempt < D::kMaxRejections && !placed; ++attempt) {
      const double sx = rng.uniform(D::kGoalSideMin, D::kGoalSideMax);
      const double sy = rng.uniform(D::kGoalSideMin, D::kGoalSideMax);
      const double x = rng.uniform(D::kGoalXMin, D::kGoalXMax);
      const double y = -side * rng.uniform(D::kGoalAbsYMin, D::kGoalAbsYMax);
      const double yaw = rng.uniform(-D::kPi, D::kPi);
      if (footprint_on_table<D>(x, y, sx, sy, yaw)) {
        goal.pose = pose_at(x, y, 0, yaw);
        goal.size = {sx, sy};
        placed = true;
      }
    }
    if (!placed) rng.fresh_stream("the goal region");
  }
  scene.goals.push_back(goal);
  const Circle goal_circle{goal.pose.position.x, goal.pose.position.y, half_diagonal(goal.size[0], goal.size[1])};

  // 4. The robots (no draws): A beside the object on the -x side facing +x, B beside the goal
  //    on the +x side facing -x; link0 at the table top's height.
  RobotPlacement a, b;
  a.name = "robot_a";
  b.name = "robot_b";
  a.model = b.model = "panda";
  a.mobile = b.mobile = true;
  a.base = pose_at(D::kBaseAX, object.pose.position.y, 0, 0);
  b.base = pose_at(D::kBaseBX, goal.pose.position.y, 0, D::kPi);
  scene.robots = {a, b};

  // 5. The number of obstacles, then each: (sides, height, centre, yaw) until it is accepted.
  const int n_obstacles = D::kObstaclesMin + int(rng.below(std::uint32_t(D::kObstaclesMax - D::kObstaclesMin + 1)));
  std::vector<Circle> circles;
  for (int i = 0; i < n_obstacles; ++i) {
    Box box;
    box.name = "obstacle_" + std::to_string(i);
    for (bool placed = false; !placed;) {
      for (int attempt = 0; attempt < D::kMaxRejections && !placed; ++attempt) {
        const double sx = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sy = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sz = rng.uniform(D::kObstacleHeightMin, D::kObstacleHeightMax);
        const double x = rng.uniform(-D::kObstacleXMax, D::kObstacleXMax);
        const double y = rng.uniform(-D::kObstacleYMax, D::kObstacleYMax);
        const double yaw = rng.uniform(-D::kPi, D::kPi);
        const Circle c{x, y, half_diagonal(sx, sy)};
        bool ok = footprint_on_table<D>(x, y, sx, sy, yaw) &&
                  distance(x, y, object_circle.x, object_circle.y) - c.r - object_circle.r >= D::kClearObject &&
                  distance(x, y, goal_circle.x, goal_circle.y) - c.r - goal_circle.r >= D::kClearGoal;
        for (const Circle& o : circles) ok = ok && distance(x, y, o.x, o.y) - c.r - o.r >= D::kClearObstacle;
        if (ok) {
          box.size = {sx, sy, sz};
          box.pose = pose_at(x, y, sz / 2, yaw);
          circles.push_back(c);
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
// kHard (docs/handover.md, "Difficulty presets")


Scene draw_hard_handover_scene(std::uint64_t seed, int draw) {
  using H = HandoverHardDistribution;
  DGCS_CHECK(draw >= 0, "draw_hard_handover_scene: draw must be >= 0");
  Scene scene = table_scene<H>("handover", seed);
  scene.difficulty = "hard";
  Draws rng("draw_hard_handover_scene", seed, H::kStream + std::uint64_t(draw) * kStreamsPerDraw, H::kMaxFreshStreams);
  // 1. Sides: sa, the sign of robot A's x (B stands at -sa); sy, the sign of the object's y.
  const double sa = rng.below(2) == 0 ? -1.0 : 1.0;
  const double sy = rng.below(2) == 0 ? 1.0 : -1.0;

  // 2. The object on A's side at one end of the table.
  const Box object = place_box(
      rng, "object", H::kMaxRejections,
      [&](Draws& g) {
        BoxDraw c;
        c.sx = g.uniform(H::kObjectSideMin, H::kObjectSideMax);
        c.sy = g.uniform(H::kObjectSideMin, H::kObjectSideMax);
        c.sz = g.uniform(H::kObjectHeightMin, H::kObjectHeightMax);
        c.x = sa * g.uniform(H::kObjectXMin, H::kObjectXMax);
        c.y = sy * g.uniform(H::kObjectAbsYMin, H::kObjectAbsYMax);
        c.yaw = g.uniform(-H::kPi, H::kPi);
        return c;
      },
      [&](const BoxDraw& c) { return footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw, 0.0005); });
  scene.objects.push_back(object);
  const Circle oc{object.pose.position.x, object.pose.position.y, half_diagonal(object.size.x, object.size.y)};

  // 3. The goal region on B's side at the other end, just larger than the object.
  const double fit = std::max(object.size.x, object.size.y);
  const Box gb = place_box(
      rng, "the goal region", H::kMaxRejections,
      [&](Draws& g) {
        BoxDraw c;
        c.sx = fit + g.uniform(H::kGoalSlackMin, H::kGoalSlackMax);
        c.sy = fit + g.uniform(H::kGoalSlackMin, H::kGoalSlackMax);
        c.sz = 0;
        c.x = -sa * g.uniform(H::kGoalXMin, H::kGoalXMax);
        c.y = -sy * g.uniform(H::kGoalAbsYMin, H::kGoalAbsYMax);
        c.yaw = g.uniform(-H::kPi, H::kPi);
        return c;
      },
      [&](const BoxDraw& c) { return footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw); });
  GoalRegion goal;
  goal.pose = gb.pose;
  goal.pose.position.z = 0;
  goal.size = {gb.size.x, gb.size.y};
  scene.goals.push_back(goal);
  const Circle gc{goal.pose.position.x, goal.pose.position.y, half_diagonal(goal.size[0], goal.size[1])};

  // 4. The nominal bases: A at (sa kBaseX, object y + jitter) facing the table, B at
  //    (-sa kBaseX, goal y + jitter).
  RobotPlacement a, b;
  a.name = "robot_a";
  b.name = "robot_b";
  a.model = b.model = "panda";
  a.mobile = b.mobile = true;
  const double ya = std::clamp(oc.y + rng.uniform(-H::kBaseYJitter, H::kBaseYJitter), -H::kBaseYMax, H::kBaseYMax);
  const double yb = std::clamp(gc.y + rng.uniform(-H::kBaseYJitter, H::kBaseYJitter), -H::kBaseYMax, H::kBaseYMax);
  a.base = pose_at(sa * H::kBaseX, ya, 0, sa < 0 ? 0.0 : H::kPi);
  b.base = pose_at(-sa * H::kBaseX, yb, 0, sa < 0 ? H::kPi : 0.0);
  scene.robots = {a, b};

  // 5. The obstacles.
  const int n = H::kObstaclesMin + int(rng.below(std::uint32_t(H::kObstaclesMax - H::kObstaclesMin + 1)));
  std::vector<Circle> placed;
  for (int i = 0; i < n; ++i) {
    const Box box = place_box(
        rng, "obstacle_" + std::to_string(i), H::kMaxRejections,
        [&](Draws& g) {
          BoxDraw c;
          const double side_min = i == 2 ? H::kMiddleSideMin : H::kObstacleSideMin;
          c.sx = g.uniform(side_min, H::kObstacleSideMax);
          c.sy = g.uniform(side_min, H::kObstacleSideMax);
          c.sz = g.uniform(i == 2 ? H::kMiddleHeightMin : (i < 2 ? H::kNearHeightMin : H::kObstacleHeightMin), H::kObstacleHeightMax);
          const double rc = half_diagonal(c.sx, c.sy);
          if (i == 0 || i == 1) {
            near_circle(g, i == 0 ? oc : gc, rc, H::kNearGapMin, H::kNearGapMax, c);
          } else if (i == 2) {
            c.x = g.uniform(-H::kMiddleX, H::kMiddleX);
            c.y = g.uniform(-H::kMiddleY, H::kMiddleY);
          } else {
            c.x = g.uniform(-H::kObstacleXMax, H::kObstacleXMax);
            c.y = g.uniform(-H::kObstacleYMax, H::kObstacleYMax);
          }
          c.yaw = g.uniform(-H::kPi, H::kPi);
          return c;
        },
        [&](const BoxDraw& c) {
          const Circle cc = c.circle();
          bool ok = footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw) && gap(cc, oc) >= H::kClearObject &&
                    gap(cc, gc) >= H::kClearGoal;
          for (const Circle& o : placed) ok = ok && gap(cc, o) >= H::kClearObstacle;
          return ok;
        });
    placed.push_back({box.pose.position.x, box.pose.position.y, half_diagonal(box.size.x, box.size.y)});
    scene.obstacles.push_back(box);
  }
  return scene;
}

}  // namespace dgcs
