// The Handover problem of one scene (paper, section 6.2, Fig. 1): two mobile Pandas, robot A
// picks the box, both hold it at the handover, robot B places it in the goal region. Variables
// and constraints: handover_eval.h; docs/handover.md. The constraint graph's sampling order
// (paper: p -> r -> t -> q):
//   P(p_h) P(p) P(r_a|p_h) P(r_b|p_h,p,r_a) P(t_a|p_h,r_a) P(t_b|p_h,r_b,t_a)
//   P(q_a1|r_a,t_a) P(q_a2|r_a,t_a,p_h) P(q_b2|r_b,t_b,p_h,q_a2,r_a) P(q_b3|r_b,t_b,p)
// (every block's variables are its last-sampled variable and that variable's parents: base_base
// makes r_a a parent of r_b, collision_arms makes it one of q_b2).
#pragma once

#include <string>

#include "dgcs/problem/handover_eval.h"
#include "dgcs/problem/task_problem.h"
#include "dgcs/scene.h"

namespace dgcs {

struct HandoverOptions {
  double collision_margin = 0.01;   // clearance of every collision pair [m]
  double finger_pad_half = 0.008;   // the finger pad: a square of this half side wholly on the face [m]
  double opening_clearance = 0.005; // an axis is graspable if the object is this much narrower
                                    // than the fingers' largest opening (0.08 m) [m]
  double base_radius = mobile::kBaseRadius;  // the bases' footprint discs [m]
  double self_collision_margin = 0.0;  // between an arm's own spheres [m] (docs/constraints.md)
  // The base box (docs/handover.md): each base within +- base_box_xy of its nominal pose in world
  // x and y and +- base_box_yaw in yaw (the base variables' bounds).
  double base_box_xy = mobile::kBaseBoxXY;    // [m]
  double base_box_yaw = mobile::kBaseBoxYaw;  // [rad]
};

class HandoverProblem final : public TaskProblem<handover::Eval> {
 public:
  // Throws dgcs::Error when the scene is not a handover scene (2 mobile robots, 1 object,
  // 1 goal region), has more than handover::kMaxObstacles obstacles, or an object no axis of
  // which fits the gripper.
  explicit HandoverProblem(const Scene& scene, const HandoverOptions& options = {});

  std::string task() const override { return "handover"; }
  // evaluate (double, float), params(), params_float(): TaskProblem's
  const HandoverOptions& options() const { return options_; }
  // The robots' nominal base poses of the scene, as (x, y, yaw).
  const double* nominal_base(int robot) const { return nominal_base_[robot]; }

 private:
  HandoverOptions options_;
  double nominal_base_[2][3];
};

// The plain-data parameters of the constraints for a scene (CPU problem and CUDA kernels alike).
handover::Params<double> make_handover_params(const Scene& scene, const HandoverOptions& options);

}  // namespace dgcs
