// The objects' canonical frames (docs/object-frames.md). A box turned by pi about its own z axis
// is the same box, and tau (depth and footprints) shows the two alike; but the variables that are
// given in an object's frame (pick-place's grasp t, X_OG) change with the turn. A network that sees
// only tau cannot know which of the two frames a scene file chose, so its seeds for t are right
// for half the scenes of a sampler that draws the yaw from [-pi, pi) and turned by pi for the
// others. The canonical frame picks one of the two from the geometry alone: the object's x axis
// points to world +x (its x component > 0, or = 0 with the y component > 0), i.e. the yaw of an
// upright box in (-pi/2, pi/2].
//
// Turning is exact (components swapped and negated, no rounding), so a solution turned to the
// canonical frame and back has its bits, and it satisfies the canonical scene's constraints as the
// original satisfies the scene's (up to the rounding of the problem's own products).
#pragma once

#include <string>
#include <vector>

#include "dgcs/scene.h"

namespace dgcs {

// Which objects of a scene are turned (by pi about their z) in their canonical frames: one flag
// per scene.objects entry.
struct ObjectTurns {
  std::vector<char> turned;
  bool any() const;
};

// Whether `task` has canonical object frames built (pick-place; handover and assembly: not yet).
bool canonical_object_frames_built(const std::string& task);

// The scene's objects in their canonical frames: the returned turns say which were turned (their
// pose's quaternion q became q * Rz(pi)). Throws dgcs::Error naming the task when it has no
// canonical frames built (canonical_object_frames_built), or naming the object when its pose's
// quaternion is not finite or not of unit norm (within 1e-6).
ObjectTurns to_canonical_object_frames(Scene& scene);

// A solution x (the task's variable layout, one row) of the scene, re-expressed for the scene with
// `turns` applied (to_canonical_object_frames), and back. Pick-place: t (X_OG) becomes
// Rz(pi)^-1 X_OG, p (X_WP) becomes X_WP Rz(pi), where the object was turned. x must hold the task's
// number of variables (`x_dim`); throws dgcs::Error otherwise.
void solution_to_turned_frames(const std::string& task, const ObjectTurns& turns, double* x, int x_dim);
void solution_from_turned_frames(const std::string& task, const ObjectTurns& turns, double* x, int x_dim);
void solution_to_turned_frames(const std::string& task, const ObjectTurns& turns, float* x, int x_dim);
void solution_from_turned_frames(const std::string& task, const ObjectTurns& turns, float* x, int x_dim);

}  // namespace dgcs
