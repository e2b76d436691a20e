// The Pick-and-Place problem of one scene (section 6.2): variables p, t, q1, q2 and the
// constraints of pick_place_eval.h, with names, bounds and the constraint graph
// P(p) P(t|p) P(q1|t) P(q2|t,p).
#pragma once

#include <memory>
#include <string>

#include "dgcs/problem/pick_place_eval.h"
#include "dgcs/problem/task_problem.h"
#include "dgcs/scene.h"

namespace dgcs {

struct PickPlaceOptions {
  double collision_margin = 0.01;   // clearance of every collision pair [m]
  double finger_pad_half = 0.008;   // the finger pad: a square of this half side wholly on the face [m]
  double opening_clearance = 0.005; // an axis is graspable if the object is this much narrower
                                    // than the fingers' largest opening (0.08 m) [m]
  // "per-box" (default): one collision row per box, the nearest sphere of all the robot's bodies;
  // "per-body": one row per (robot body, box) pair. Measured (4 scenes x 16 Rand seeds, Ipopt +
  // the block LDL^T solver, CPU time on the loaded dev machine): per-body 43/64 feasible at
  // 136 ms a solve, per-box 48/64 at 57 ms (a smaller KKT system). docs/constraints.md.
  std::string collision_rows = "per-box";
  double self_collision_margin = 0.0;  // clearance between the arm's own spheres [m] (docs/constraints.md)
};

class PickPlaceProblem final : public TaskProblem<pick_place::Eval> {
 public:
  // Throws dgcs::Error when the scene is not a pick-place scene, has too many obstacles
  // (more than pick_place::kMaxObstacles), or an object no axis of which fits the gripper.
  explicit PickPlaceProblem(const Scene& scene, const PickPlaceOptions& options = {});

  std::string task() const override { return "pick-place"; }
  // evaluate (double, float), params(), params_float(): TaskProblem's
  const PickPlaceOptions& options() const { return options_; }

 private:
  PickPlaceOptions options_;
};

// The plain-data parameters of the constraints for a scene (used by the CPU problem and the
// CUDA kernels alike).
pick_place::Params<double> make_pick_place_params(const Scene& scene, const PickPlaceOptions& options);

// Names of the Panda's collision bodies: link0..link7, hand, finger_left, finger_right; and
// "robot" (index panda::kNumBodies) for a row over all of them.
const char* panda_body_name(int body);

}  // namespace dgcs
