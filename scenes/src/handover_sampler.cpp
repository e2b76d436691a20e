// The Handover instance distribution (docs/handover.md, "Scene distribution"). Every random
// number comes from one PhiloxStream and is used in plain double arithmetic in the documented
// order, so a seed gives the same scene everywhere; changing the order changes every scene
// (tests/test_handover_task.cpp, HandoverSampler.SameSeedSameSceneAndGoldenValues, has golden
// values).
#include "dgcs/scenes/handover_sampler.h"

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

}  // namespace dgcs
