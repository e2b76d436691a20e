// The Assembly problem of one scene (section 6.2, Fig. 5): two mobile Pandas A and B pick one
// box each and hold them assembled into a T in the air. Variables p_1, p_2, r_a, r_b, t_a, t_b,
// q_a1, q_b1, q_a2, q_b2 and the constraints of assembly_eval.h, with names, bounds and the
// constraint graph (sampling order p -> r -> t -> q):
//   P(p_1) P(p_2|p_1) P(r_a|p_1) P(r_b|p_2,r_a) P(t_a|p_1,r_a) P(t_b|p_2,r_b)
//   P(q_a1|r_a,t_a) P(q_b1|r_b,t_b,q_a1,r_a) P(q_a2|r_a,t_a,p_1,p_2) P(q_b2|r_b,t_b,p_2,q_a2,r_a,p_1)
// (every block's variables are its last-sampled variable and that variable's parents: A at the
// assembly clears object 2, B clears object 1 and arm A).
// docs/assembly.md explains the model.
#pragma once

#include <string>

#include "dgcs/problem/assembly_eval.h"
#include "dgcs/problem/task_problem.h"
#include "dgcs/scene.h"

namespace dgcs {

struct AssemblyOptions {
  double collision_margin = 0.01;   // clearance of every collision pair [m]
  double finger_pad_half = 0.008;   // the finger pad: a square of this half side wholly on the face [m]
  double opening_clearance = 0.005; // an axis is graspable if the object is this much narrower
                                    // than the fingers' largest opening (0.08 m) [m]
  // Stable contact of the T: object 2's axis pierces object 1's +y face at least contact_inset
  // inside the face's edges (the contact patch then holds a disc of that radius around it) and
  // within middle_fraction of the face's half length from its middle (a T, not an L).
  double contact_inset = 0.01;      // [m]
  double middle_fraction = 0.5;
  double height_min = 0.10;         // object 1's centre above the table top at the assembly [m]
  double height_max = 0.80;
  double base_radius = mobile::kBaseRadius;
  double self_collision_margin = 0.0;  // between an arm's own spheres [m] (docs/constraints.md)
  // The base box (docs/assembly.md): each base within +- base_box_xy of its nominal pose in world
  // x and y and +- base_box_yaw in yaw (the base variables' bounds).
  double base_box_xy = mobile::kBaseBoxXY;    // [m]
  double base_box_yaw = mobile::kBaseBoxYaw;  // [rad]
};

class AssemblyProblem final : public TaskProblem<assembly::Eval> {
 public:
  // Throws dgcs::Error when the scene is not an assembly scene (two mobile Pandas, two objects,
  // no goal), has too many obstacles (more than assembly::kMaxObstacles), an object no axis of
  // which fits the gripper, or objects too small for the contact's inset.
  explicit AssemblyProblem(const Scene& scene, const AssemblyOptions& options = {});

  std::string task() const override { return "assembly"; }
  // evaluate (double, float), params(), params_float(): TaskProblem's
  const AssemblyOptions& options() const { return options_; }
  const Scene& scene() const { return scene_; }
  // The robots' nominal base poses of the scene, as (x, y, yaw): the centres of the base boxes.
  const double* nominal_base(int robot) const { return nominal_base_[robot]; }

 private:
  AssemblyOptions options_;
  Scene scene_;
  double nominal_base_[2][3];
};

// The plain-data parameters of the constraints for a scene.
assembly::Params<double> make_assembly_params(const Scene& scene, const AssemblyOptions& options);
assembly::Params<float> to_float(const assembly::Params<double>& P);

}  // namespace dgcs
