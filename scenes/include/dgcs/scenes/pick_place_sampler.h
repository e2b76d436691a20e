// Random Pick-and-Place instances (paper, section 6.2): a table, a fixed Panda at its edge, one
// box object, one rectangular goal region and 3-5 box obstacles. The distribution and the order
// of the random draws are documented in docs/scene-format.md ("Pick-and-Place distribution");
// the same seed gives the same scene on every machine.
#pragma once

#include <cstdint>

#include "dgcs/scene.h"

namespace dgcs {

// The parameters of the distribution (metres, radians). Angles are measured at the robot base
// from +x; a "reach zone" point is base + r (cos a, sin a).
struct PickPlaceDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E001;  // PhiloxStream(seed, kStream)
  static constexpr double kPi = 3.141592653589793;
  static constexpr double kDeg = kPi / 180.0;

  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};
  static constexpr double kBaseX = -0.35;  // the robot base, at (kBaseX, 0, 0)

  // Object: box sizes, and its centre in the reach zone.
  static constexpr double kObjectSideMin = 0.03, kObjectSideMax = 0.07;  // x and y
  static constexpr double kObjectHeightMin = 0.04, kObjectHeightMax = 0.14;
  static constexpr double kReachRMin = 0.35, kReachRMax = 0.70;
  static constexpr double kReachAngle = 70 * kDeg;  // a in [-kReachAngle, kReachAngle]

  // Goal region: sides, centre in the reach zone, at least kGoalObjectDistance from the object.
  static constexpr double kGoalSideMin = 0.10, kGoalSideMax = 0.20;
  static constexpr double kGoalObjectDistance = 0.25;

  // Obstacles.
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.04, kObstacleSideMax = 0.12;  // x and y
  static constexpr double kObstacleHeightMin = 0.05, kObstacleHeightMax = 0.25;
  static constexpr double kObstacleRMin = 0.25, kObstacleRMax = 0.75;
  static constexpr double kObstacleAngle = 80 * kDeg;
  // Clearances between bounding circles (half the footprint diagonal).
  static constexpr double kClearObject = 0.05, kClearGoal = 0.03, kClearObstacle = 0.01;

  // After this many rejected attempts for one item, its draws restart from a fresh stream;
  // after kMaxFreshStreams fresh streams in one scene, sampling fails with dgcs::Error.
  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// The kHard preset (docs/scene-format.md, "Difficulty presets"): the object and the goal near the
// arm's reach limit, a goal region that just fits the object, obstacles up to 0.4 m tall next to
// the object, next to the goal and between the robot and the object. The knobs are named so they
// can be re-tuned (the calibration: bench/results/trials_*_hard_*.json).
struct PickPlaceHardDistribution {
  static constexpr std::uint64_t kStream = 0x5CE7E101;  // draw d: kStream + d * 0x100 (+ fresh k)
  static constexpr double kPi = 3.141592653589793;
  static constexpr double kDeg = kPi / 180.0;
  static constexpr double kTableSize[3] = {0.8, 1.6, 0.05};
  static constexpr double kBaseX = -0.35;

  // Object: sizes as kEasy; centre (r, a) around the base, further out.
  static constexpr double kObjectSideMin = 0.03, kObjectSideMax = 0.07;
  static constexpr double kObjectHeightMin = 0.04, kObjectHeightMax = 0.14;
  static constexpr double kReachRMin = 0.55, kReachRMax = 0.78;
  static constexpr double kReachAngle = 75 * kDeg;
  // Goal region: each side = the object's larger footprint side + U[kGoalSlackMin, kGoalSlackMax).
  static constexpr double kGoalSlackMin = 0.005, kGoalSlackMax = 0.03;
  static constexpr double kGoalRMin = 0.45, kGoalRMax = 0.78;
  static constexpr double kGoalObjectDistance = 0.30;

  // Obstacles: obstacle_0 next to the object, obstacle_1 next to the goal, obstacle_2 between
  // the base and the object, obstacle_3 next to the object again (another side blocked), the
  // rest anywhere in (kObstacleRMin..RMax, +-kObstacleAngle).
  static constexpr int kObstaclesMin = 3, kObstaclesMax = 5;
  static constexpr double kObstacleSideMin = 0.05, kObstacleSideMax = 0.16;
  static constexpr double kObstacleHeightMin = 0.08, kObstacleHeightMax = 0.40;
  static constexpr double kObstacleRMin = 0.25, kObstacleRMax = 0.80;
  static constexpr double kObstacleAngle = 85 * kDeg;
  // Next to the object / goal: bounding-circle gap U[kNearGapMin, kNearGapMax), direction uniform.
  static constexpr double kNearGapMin = 0.01, kNearGapMax = 0.04;
  // Between: at U[kBetweenMin, kBetweenMax) of the way from the base to the object, U(+-kBetweenLateral) aside.
  static constexpr double kBetweenMin = 0.45, kBetweenMax = 0.80, kBetweenLateral = 0.08;
  // Clearances (bounding circles): object, goal region, other obstacles; the base's keep-out radius.
  static constexpr double kClearObject = 0.015, kClearGoal = 0.0, kClearObstacle = 0.005;
  static constexpr double kBaseKeepOut = 0.15;  // obstacle circle at least this from the base

  static constexpr int kMaxRejections = 1000;
  static constexpr int kMaxFreshStreams = 64;
};

// One instance of the kEasy preset (the version-1 distribution). Deterministic: a function of
// `seed` only.
Scene sample_pick_place_scene(std::uint64_t seed);
// Draw `draw` of the kHard preset's geometry (unchecked for solvability: TaskSpec::sample_scene
// checks and redraws).
Scene draw_hard_pick_place_scene(std::uint64_t seed, int draw);

namespace detail {
// The sampler with another rejection limit than kMaxRejections: for tests of the fresh-stream
// fallback, which the real limit never reaches.
Scene sample_pick_place_scene(std::uint64_t seed, int max_rejections);
}  // namespace detail

}  // namespace dgcs
