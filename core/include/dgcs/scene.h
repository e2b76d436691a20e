// A problem instance: the world that constraints, images and pictures are made from.
// Units: metres and radians. Frames: W is the world (origin at the centre of the table's top
// surface, z up). Boxes are given by their full side lengths (`size`) and the pose X_WB of their
// centre. The schema of the JSON form is docs/scene-format.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/math/se3.h"

namespace dgcs {

// A pose as it is stored in files: position and unit quaternion (w, x, y, z).
struct PoseWxyz {
  Vec3d position{0, 0, 0};
  Quatd quat_wxyz{1, 0, 0, 0};
  Posed to_pose() const { return pose_from(position, quat_wxyz); }
};

struct Box {
  std::string name;
  PoseWxyz pose;         // X_WB: the box centre in the world
  Vec3d size{0, 0, 0};   // full side lengths along the box's own x, y, z axes
};

// A robot's base frame in the world. A mobile robot's base pose is a variable of the problem;
// `base` is then its nominal (initial) pose.
struct RobotPlacement {
  std::string name;      // e.g. "panda"
  std::string model;     // robot model name: "panda"
  PoseWxyz base;         // X_W_base (the arm's link0 frame)
  bool mobile = false;
};

// A rectangular goal region on the table top: frame G at the region's centre (z up, on the
// top surface), `size` the full side lengths along G's x and y.
struct GoalRegion {
  PoseWxyz pose;
  std::array<double, 2> size{0, 0};
};

struct Scene {
  // 2: adds `difficulty` (version-1 files are read with difficulty "none"; docs/scene-format.md).
  static constexpr int kFormatVersion = 2;
  int version = kFormatVersion;
  std::string task;                  // "pick-place", later "assembly", "handover"
  std::uint64_t seed = 0;            // the sampler's seed (0 for hand-made scenes)
  // The preset the sampler drew it from: "easy", "hard", or "none" (hand-made, or a version-1
  // file, which did not record it).
  std::string difficulty = "none";
  Box table;                         // the table's top surface is at z = 0
  std::vector<RobotPlacement> robots;
  std::vector<Box> obstacles;
  std::vector<Box> objects;          // objects to manipulate, initial poses
  std::vector<GoalRegion> goals;     // pick-place: one goal region
};

}  // namespace dgcs
