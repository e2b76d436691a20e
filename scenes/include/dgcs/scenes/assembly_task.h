// The Assembly task as a TaskSpec (scenes/include/dgcs/scenes/task.h): the sampler of
// assembly_sampler.h, AssemblyProblem, a Rand reference point, the modes and the
// diversity-ensuring sampling sequence of the datasets, and the solution picture.
//
// A mode is discrete: for each robot, the pair of opposite faces its fingers are on (the grasp
// axis k of its object) and the side its gripper comes from (the object axis its approach
// direction, the TCP's z, is closest to, and the sign). Listed (modes()) are those that can be
// feasible with the object upright on the table at the pick: fingers not closing along the
// object's z (one finger would be under the object; kept only for an object that fits the
// gripper on z alone), no approach from below (+z), no approach
// through the T's contact: not from object 1's +y side (TCP z along -y), not from object 2's -x
// end (TCP z along +x). For the objects of the scene distribution (only y and z fit the gripper)
// that leaves A: grasp=y approach -z, +x, -x; B: grasp=y approach -z, -x: 6 modes.
//
// The sequence inside a mode (the order p -> r -> t -> q of the constraint graph):
//   p_1  the T's bar: centre above the midpoint of the two objects' initial positions
//        +- 0.12 m in x and y, 0.25-0.45 m above the table; yaw uniform (its +y face, where the
//        stem goes, at U(-180, 180) deg from the direction object 1 -> object 2), rolled about
//        its long axis by U(-20, 20) deg;
//   p_2  on the T manifold: spin about the face normal U(-180, 180) deg, the stem's axis at
//        U(-0.9, 0.9) x the allowed half extents of the face;
//   r_a, r_b  each base outside the table at the long side nearest its object, 1-8 cm beyond
//        the clearance, along that side at the midpoint of its object's initial and assembled
//        positions +- 0.2 m, facing that midpoint +- 0.3 rad; then clamped into 90 % of the
//        problem's base box around the nominal pose (the yaw shifted by 2 pi next to it first);
//   t_a, t_b  fingers closing along +-e_k (sign uniform); top approaches tilted about e_k by
//        U(-30, 30) deg, end approaches by 20-40 deg downwards (the hand above the table at the
//        pick; below 45, the boundary with the top approach's mode); the TCP midway between the faces, 8-22 mm behind the entry face, and along the
//        third axis away from the T's contact (object 1: on the other side of the stem; object 2:
//        towards its free end);
//   q_*  damped-least-squares IK of the four TCP poses from each base (panda::solve_tcp_ik from
//        the ready pose turned towards the target, then random starts; the first that converges,
//        else the closest).
// The seed then goes to the projection, which decides feasibility. docs/assembly.md.
#pragma once

#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

const TaskSpec& assembly_task();

struct AssemblyGrasp {
  int grasp_axis = 1;      // 0 x, 1 y, 2 z of the object: the fingers close along it
  int approach_axis = 2;   // the object axis the approach direction (TCP z) is closest to
  int approach_sign = -1;  // its sign
  bool operator==(const AssemblyGrasp& o) const {
    return grasp_axis == o.grasp_axis && approach_axis == o.approach_axis && approach_sign == o.approach_sign;
  }
};

struct AssemblyMode {
  AssemblyGrasp a, b;  // robot A's grasp of object 1, robot B's of object 2
  std::string label() const;  // e.g. "a: grasp=y approach=-z, b: grasp=y approach=-x"
  bool operator==(const AssemblyMode& o) const { return a == o.a && b == o.b; }
};

// Mode codes: 12 * grasp_code(a) + grasp_code(b), grasp_code = grasp_axis * 4 + (index of the
// approach axis among the two other axes) * 2 + [approach_sign > 0], in [0, 144).
constexpr int kAssemblyModeCodes = 144;
int assembly_mode_code(const AssemblyMode& mode);
AssemblyMode assembly_mode_of_code(int code);  // throws dgcs::Error outside [0, 144)

// The modes listed above, for the problem's objects.
std::vector<AssemblyMode> assembly_modes(const AssemblyProblem& problem);
// The mode of a variable assignment x (from t_a and t_b).
AssemblyMode classify_assembly_mode(const AssemblyProblem& problem, const double* x);
// A seed of the sequence above inside `mode`, drawn from rng only.
std::vector<double> sample_assembly_seed(const AssemblyProblem& problem, const AssemblyMode& mode, PhiloxStream& rng);

// The Rand seeder's reference point: the bar 0.3 m above the table's centre with its +y face
// towards robot B's nominal base, the stem on it (no spin, centred), both robots at their
// nominal bases in the ready pose, top grasps (fingers along y) away from the contact.
std::vector<double> assembly_reference(const AssemblyProblem& problem);

}  // namespace dgcs
