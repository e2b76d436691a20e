// The Assembly instance distribution (docs/assembly.md, "Scene distribution"). Every random
// number comes from one PhiloxStream and is used in plain double arithmetic in the documented
// order, so a seed gives the same scene everywhere. Changing the order of the draws changes every
// scene: the golden values in tests/test_assembly_sampler.cpp catch that.
#include "dgcs/scenes/assembly_sampler.h"

#include <cmath>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "scene_sampling.h"

namespace dgcs {
namespace {

using D = AssemblyDistribution;

using namespace scene_sampling;  // Circle, distance, ..., Draws, table_scene

}  // namespace

Scene sample_assembly_scene(std::uint64_t seed) {
  Scene scene = table_scene<D>("assembly", seed);
  scene.difficulty = "easy";

  auto rng = Draws::of<D>("sample_assembly_scene", seed);

  // 1. The nominal bases: y of robot_a, then y of robot_b.
  const double base_y[2] = {rng.uniform(-D::kBaseYRange, D::kBaseYRange), rng.uniform(-D::kBaseYRange, D::kBaseYRange)};
  for (int a = 0; a < 2; ++a) {
    RobotPlacement robot;
    robot.name = a == 0 ? "robot_a" : "robot_b";
    robot.model = "panda";
    robot.base = pose_at(a == 0 ? -D::kBaseX : D::kBaseX, base_y[a], 0, a == 0 ? 0.0 : D::kPi);
    robot.mobile = true;
    scene.robots.push_back(robot);
  }

  // 2. The objects, object_1 then object_2: sizes (long, short, short), then (|x|, y offset, yaw)
  //    until the footprint lies on the table (and object_2 is clear of object_1).
  std::vector<Circle> object_circles;
  for (int o = 0; o < 2; ++o) {
    Box box;
    box.name = o == 0 ? "object_1" : "object_2";
    const double sx = rng.uniform(D::kLongMin, D::kLongMax);
    const double sy = rng.uniform(D::kShortMin, D::kShortMax);
    const double sz = rng.uniform(D::kShortMin, D::kShortMax);
    const double side = o == 0 ? -1.0 : 1.0;
    for (bool placed = false; !placed;) {
      for (int attempt = 0; attempt < D::kMaxRejections && !placed; ++attempt) {
        const double x = side * rng.uniform(D::kObjectXMin, D::kObjectXMax);
        const double y = base_y[o] + rng.uniform(-D::kObjectYRange, D::kObjectYRange);
        const double yaw = rng.uniform(-D::kPi, D::kPi);
        const Circle c{x, y, half_diagonal(sx, sy)};
        bool ok = footprint_on_table<D>(x, y, sx, sy, yaw, D::kObjectEdgeInset);
        for (const Circle& other : object_circles)
          ok = ok && distance(c.x, c.y, other.x, other.y) - c.r - other.r >= D::kClearObject;
        if (ok) {
          box.size = {sx, sy, sz};
          box.pose = pose_at(x, y, sz / 2, yaw);
          object_circles.push_back(c);
          placed = true;
        }
      }
      if (!placed) rng.fresh_stream(box.name);
    }
    scene.objects.push_back(box);
  }

  // 3. The number of obstacles, then each obstacle: (sizes, x, y, yaw) until its footprint lies
  //    on the table, clear of both objects and of the obstacles before it.
  const int n_obstacles = D::kObstaclesMin + int(rng.below(std::uint32_t(D::kObstaclesMax - D::kObstaclesMin + 1)));
  std::vector<Circle> obstacle_circles;
  for (int i = 0; i < n_obstacles; ++i) {
    Box box;
    box.name = "obstacle_" + std::to_string(i);
    for (bool placed = false; !placed;) {
      for (int attempt = 0; attempt < D::kMaxRejections && !placed; ++attempt) {
        const double sx = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sy = rng.uniform(D::kObstacleSideMin, D::kObstacleSideMax);
        const double sz = rng.uniform(D::kObstacleHeightMin, D::kObstacleHeightMax);
        const double x = rng.uniform(-D::kTableSize[0] / 2, D::kTableSize[0] / 2);
        const double y = rng.uniform(-D::kTableSize[1] / 2, D::kTableSize[1] / 2);
        const double yaw = rng.uniform(-D::kPi, D::kPi);
        const Circle c{x, y, half_diagonal(sx, sy)};
        bool ok = footprint_on_table<D>(x, y, sx, sy, yaw, 0.0);
        for (const Circle& o : object_circles) ok = ok && distance(c.x, c.y, o.x, o.y) - c.r - o.r >= D::kClearObject;
        for (const Circle& o : obstacle_circles)
          ok = ok && distance(c.x, c.y, o.x, o.y) - c.r - o.r >= D::kClearObstacle;
        if (ok) {
          box.size = {sx, sy, sz};
          box.pose = pose_at(x, y, sz / 2, yaw);
          obstacle_circles.push_back(c);
          placed = true;
        }
      }
      if (!placed) rng.fresh_stream(box.name);
    }
    scene.obstacles.push_back(box);
  }
  return scene;
}

// ---------------------------------------------------------------------------------------------
// kHard (docs/assembly.md, "Difficulty presets")

Scene draw_hard_assembly_scene(std::uint64_t seed, int draw) {
  using H = AssemblyHardDistribution;
  DGCS_CHECK(draw >= 0, "draw_hard_assembly_scene: draw must be >= 0");
  Scene scene = table_scene<H>("assembly", seed);
  scene.difficulty = "hard";
  Draws rng("draw_hard_assembly_scene", seed, H::kStream + std::uint64_t(draw) * kStreamsPerDraw, H::kMaxFreshStreams);
  // 1. Sides: sa, the sign of robot A's x (B at -sa); sy, the sign of A's nominal y (B's: -sy).
  const double sa = rng.below(2) == 0 ? -1.0 : 1.0;
  const double sy = rng.below(2) == 0 ? 1.0 : -1.0;
  const double base_y[2] = {sy * rng.uniform(H::kBaseAbsYMin, H::kBaseAbsYMax), -sy * rng.uniform(H::kBaseAbsYMin, H::kBaseAbsYMax)};
  const double base_x[2] = {sa * H::kBaseX, -sa * H::kBaseX};
  for (int a = 0; a < 2; ++a) {
    RobotPlacement robot;
    robot.name = a == 0 ? "robot_a" : "robot_b";
    robot.model = "panda";
    robot.base = pose_at(base_x[a], base_y[a], 0, base_x[a] < 0 ? 0.0 : H::kPi);
    robot.mobile = true;
    scene.robots.push_back(robot);
  }

  // 2. The objects: sizes, then (|x|, y offset, yaw) on its robot's half.
  std::vector<Circle> objects;
  for (int o = 0; o < 2; ++o) {
    const double sx = rng.uniform(H::kLongMin, H::kLongMax);
    const double sy2 = rng.uniform(H::kShortMin, H::kShortMax);
    const double sz = rng.uniform(H::kShortMin, H::kShortMax);
    const double side = base_x[o] < 0 ? -1.0 : 1.0;
    const Box box = place_box(
        rng, o == 0 ? "object_1" : "object_2", H::kMaxRejections,
        [&](Draws& g) {
          BoxDraw c{0, 0, sx, sy2, sz, 0};
          c.x = side * g.uniform(H::kObjectXMin, H::kObjectXMax);
          c.y = base_y[o] + g.uniform(-H::kObjectYRange, H::kObjectYRange);
          c.yaw = g.uniform(-H::kPi, H::kPi);
          return c;
        },
        [&](const BoxDraw& c) {
          bool ok = footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw, H::kObjectEdgeInset);
          for (const Circle& other : objects) ok = ok && gap(c.circle(), other) >= H::kClearObjects;
          return ok;
        });
    objects.push_back({box.pose.position.x, box.pose.position.y, half_diagonal(box.size.x, box.size.y)});
    scene.objects.push_back(box);
  }

  // 3. The obstacles.
  const int n = H::kObstaclesMin + int(rng.below(std::uint32_t(H::kObstaclesMax - H::kObstaclesMin + 1)));
  std::vector<Circle> placed;
  for (int i = 0; i < n; ++i) {
    const Box box = place_box(
        rng, "obstacle_" + std::to_string(i), H::kMaxRejections,
        [&](Draws& g) {
          BoxDraw c;
          c.sx = g.uniform(H::kObstacleSideMin, H::kObstacleSideMax);
          c.sy = g.uniform(H::kObstacleSideMin, H::kObstacleSideMax);
          c.sz = g.uniform(i == 2 ? H::kMiddleHeightMin : (i < 2 ? H::kNearHeightMin : H::kObstacleHeightMin), H::kObstacleHeightMax);
          const double rc = half_diagonal(c.sx, c.sy);
          if (i == 0 || i == 1) {
            near_circle(g, objects[size_t(i)], rc, H::kNearGapMin, H::kNearGapMax, c);
          } else if (i == 2) {
            c.x = g.uniform(-H::kMiddleX, H::kMiddleX);
            c.y = g.uniform(-H::kMiddleY, H::kMiddleY);
          } else {
            c.x = g.uniform(-H::kTableSize[0] / 2, H::kTableSize[0] / 2);
            c.y = g.uniform(-H::kTableSize[1] / 2, H::kTableSize[1] / 2);
          }
          c.yaw = g.uniform(-H::kPi, H::kPi);
          return c;
        },
        [&](const BoxDraw& c) {
          const Circle cc = c.circle();
          bool ok = footprint_on_table<H>(c.x, c.y, c.sx, c.sy, c.yaw);
          for (const Circle& o : objects) ok = ok && gap(cc, o) >= H::kClearObject;
          for (const Circle& o : placed) ok = ok && gap(cc, o) >= H::kClearObstacle;
          return ok;
        });
    placed.push_back({box.pose.position.x, box.pose.position.y, half_diagonal(box.size.x, box.size.y)});
    scene.obstacles.push_back(box);
  }
  return scene;
}

}  // namespace dgcs
