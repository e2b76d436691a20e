// Random Assembly instances (paper, section 6.2): the table of Pick-and-Place, two mobile Pandas
// at its long sides (robot_a at x < 0, robot_b at x > 0; their `base` is a nominal pose, the
// problem's base variables may move them), two box objects upright on the table (object_1, the
// T's bar, on A's half; object_2, the T's stem, on B's half), no goal region, 3-5 box obstacles.
// The distribution and the order of the random draws are documented in docs/assembly.md
// ("Scene distribution"); the same seed gives the same scene on every machine.
#pragma once

#include <cstdint>

#include "dgcs/scene.h"

namespace dgcs {

struct AssemblyDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E002;  // PhiloxStream(seed, kStream)
  static constexpr double kPi = 3.141592653589793;

  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};  // as Pick-and-Place, top at z = 0
  // Nominal bases: (-kBaseX, y_a, yaw 0) and (+kBaseX, y_b, yaw pi), y uniform in +-kBaseYRange.
  static constexpr double kBaseX = 0.70;  // the disc 0.05 m off the table edge
  static constexpr double kBaseYRange = 0.45;

  // Objects: the long side along the object's x, the other two fit the gripper (<= 0.075 m).
  static constexpr double kLongMin = 0.12, kLongMax = 0.22;
  static constexpr double kShortMin = 0.035, kShortMax = 0.06;
  // Object centres: |x| in [kObjectXMin, kObjectXMax] on its robot's half, y within
  // kObjectYRange of its robot's nominal base y, yaw uniform; the footprint at least
  // kObjectEdgeInset inside the table's edges.
  static constexpr double kObjectXMin = 0.08, kObjectXMax = 0.32;
  static constexpr double kObjectYRange = 0.35;
  static constexpr double kObjectEdgeInset = 0.02;

  // Obstacles: as Pick-and-Place's, anywhere on the table.
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.04, kObstacleSideMax = 0.12;  // x and y
  static constexpr double kObstacleHeightMin = 0.05, kObstacleHeightMax = 0.25;
  // Clearances between bounding circles (half the footprint diagonal).
  static constexpr double kClearObject = 0.05, kClearObstacle = 0.01;

  // After this many rejected attempts for one item, its draws restart from a fresh stream
  // (kStream + k); after kMaxFreshStreams in one scene, sampling fails with dgcs::Error.
  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// The kHard preset (docs/assembly.md, "Difficulty presets"): the long side robot A stands at
// drawn per instance; the nominal bases at opposite ends along y (so the T is assembled between
// them, at both arms' stretch); each object towards the table's centre line, far from its own
// robot; obstacles up to 0.4 m tall next to each object and in the middle of the table.
struct AssemblyHardDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E102;  // draw d: kStream + d * 0x100 (+ fresh k)
  static constexpr double kPi = 3.141592653589793;
  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};
  static constexpr double kBaseX = 0.70;                         // |x| of both nominal bases
  static constexpr double kBaseAbsYMin = 0.15, kBaseAbsYMax = 0.50;  // A at sy * U, B at -sy * U
  static constexpr double kLongMin = 0.12, kLongMax = 0.22;
  static constexpr double kShortMin = 0.035, kShortMax = 0.06;
  // Object centres: |x| from the centre line towards its robot's edge, y within kObjectYRange of
  // its robot's nominal y; footprint kObjectEdgeInset inside the edges.
  static constexpr double kObjectXMin = 0.0, kObjectXMax = 0.15;
  static constexpr double kObjectYRange = 0.30;
  static constexpr double kObjectEdgeInset = 0.02;
  // Obstacles: obstacle_0 next to object_1, obstacle_1 next to object_2, obstacle_2 in the middle
  // (|x| <= kMiddleX, |y| <= kMiddleY, at least kMiddleHeightMin tall), the rest anywhere.
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.05, kObstacleSideMax = 0.16;
  static constexpr double kObstacleHeightMin = 0.08, kObstacleHeightMax = 0.40;
  // obstacle_0 / obstacle_1: bounding-circle gap to their object U[kNearGapMin, kNearGapMax), at
  // least kNearHeightMin tall (they block the side and end grasps of their object)
  static constexpr double kNearGapMin = 0.005, kNearGapMax = 0.03, kNearHeightMin = 0.15;
  static constexpr double kMiddleX = 0.12, kMiddleY = 0.20, kMiddleHeightMin = 0.30;
  static constexpr double kClearObject = 0.015, kClearObstacle = 0.005, kClearObjects = 0.05;

  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// One instance of the kEasy preset (the version-1 distribution). Deterministic: a function of
// `seed` only.
Scene sample_assembly_scene(std::uint64_t seed);
// Draw `draw` of the kHard preset's geometry (unchecked: TaskSpec::sample_scene checks).
Scene draw_hard_assembly_scene(std::uint64_t seed, int draw);

}  // namespace dgcs
