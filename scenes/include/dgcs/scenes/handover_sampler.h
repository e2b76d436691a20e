// Random Handover instances (paper, section 6.2, Fig. 1): a table, two mobile Pandas on its
// two long sides, one box object in one half of the table (along y), a rectangular goal region
// in the other half, 3-5 box obstacles. The object is out of robot B's reach and near A's side,
// the goal near B's side, so that A picks, hands over, and B places. The distribution and the
// order of the random draws are documented in docs/handover.md ("Scene distribution"); the same
// seed gives the same scene on every machine.
#pragma once

#include <cstdint>

#include "dgcs/scene.h"

namespace dgcs {

// The parameters of the distribution (metres, radians). World frame as every task's: the
// table top's centre at the origin, the table spans x in [-0.4, 0.4], y in [-0.8, 0.8].
struct HandoverDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E003;  // PhiloxStream(seed, kStream)
  static constexpr double kPi = 3.141592653589793;

  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};
  // Nominal bases (x, y = the object's y for A, the goal's y for B; yaw facing the table):
  // link0 0.3 m from the long edges, the footprint disc (0.25 m) just clear of the table.
  static constexpr double kBaseAX = -0.70, kBaseBX = 0.70;

  // The object: sides, and its centre (x, |y|) on A's side, in the half y * side > 0.
  static constexpr double kObjectSideMin = 0.03, kObjectSideMax = 0.07;  // x and y
  static constexpr double kObjectHeightMin = 0.04, kObjectHeightMax = 0.14;
  static constexpr double kObjectXMin = -0.28, kObjectXMax = -0.05;
  static constexpr double kObjectAbsYMin = 0.30, kObjectAbsYMax = 0.65;

  // The goal region: sides, centre (x, |y|) on B's side, in the other half.
  static constexpr double kGoalSideMin = 0.10, kGoalSideMax = 0.20;
  static constexpr double kGoalXMin = 0.05, kGoalXMax = 0.25;
  static constexpr double kGoalAbsYMin = 0.30, kGoalAbsYMax = 0.60;

  // Obstacles: anywhere on the table (centres in the margin-shrunk top), clear of the object,
  // the goal region and each other (bounding circles: half the footprint diagonal).
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.04, kObstacleSideMax = 0.12;
  static constexpr double kObstacleHeightMin = 0.05, kObstacleHeightMax = 0.25;
  static constexpr double kObstacleXMax = 0.35, kObstacleYMax = 0.75;  // |x|, |y| of the centre
  static constexpr double kClearObject = 0.05, kClearGoal = 0.03, kClearObstacle = 0.01;

  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// The kHard preset (docs/handover.md, "Difficulty presets"): the long side robot A stands at
// (and with it every x) drawn per instance, the object and the goal far apart at opposite ends
// of the table near the robots' reach limit, a goal region that just fits the object, obstacles
// up to 0.4 m tall next to the object, next to the goal and in the middle of the table (where
// the handover happens), nominal bases near the object's / the goal's y.
struct HandoverHardDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E103;  // draw d: kStream + d * 0x100 (+ fresh k)
  static constexpr double kPi = 3.141592653589793;
  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};
  static constexpr double kBaseX = 0.70;          // |x| of both nominal bases (A at sa * kBaseX)
  static constexpr double kBaseYJitter = 0.15;    // nominal base y = the object's (goal's) y + U(+-)
  static constexpr double kBaseYMax = 0.75;       // |nominal base y| clamped to this

  static constexpr double kObjectSideMin = 0.03, kObjectSideMax = 0.07;
  static constexpr double kObjectHeightMin = 0.04, kObjectHeightMax = 0.14;
  // |x| measured from the table's centre towards the robot's own edge; |y| towards its end.
  static constexpr double kObjectXMin = 0.0, kObjectXMax = 0.28;
  static constexpr double kObjectAbsYMin = 0.45, kObjectAbsYMax = 0.72;
  static constexpr double kGoalSlackMin = 0.005, kGoalSlackMax = 0.03;
  static constexpr double kGoalXMin = 0.0, kGoalXMax = 0.25;
  static constexpr double kGoalAbsYMin = 0.40, kGoalAbsYMax = 0.68;

  // Obstacles: obstacle_0 next to the object and obstacle_1 next to the goal, both at least
  // kNearHeightMin tall; obstacle_2 in the middle (|x| <= kMiddleX, |y| <= kMiddleY) at least
  // kMiddleHeightMin tall with sides at least kMiddleSideMin, the rest anywhere.
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.05, kObstacleSideMax = 0.16;
  static constexpr double kObstacleHeightMin = 0.08, kObstacleHeightMax = 0.40;
  static constexpr double kNearGapMin = 0.005, kNearGapMax = 0.03, kNearHeightMin = 0.15;
  static constexpr double kMiddleX = 0.12, kMiddleY = 0.20, kMiddleHeightMin = 0.35, kMiddleSideMin = 0.10;
  static constexpr double kObstacleXMax = 0.35, kObstacleYMax = 0.75;
  static constexpr double kClearObject = 0.015, kClearGoal = 0.0, kClearObstacle = 0.005;

  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// One instance of the kEasy preset (the version-1 distribution). Deterministic: a function of
// `seed` only.
Scene sample_handover_scene(std::uint64_t seed);
// Draw `draw` of the kHard preset's geometry (unchecked: TaskSpec::sample_scene checks).
Scene draw_hard_handover_scene(std::uint64_t seed, int draw);

}  // namespace dgcs
