// The Handover task as a TaskSpec (scenes/include/dgcs/scenes/task.h): the scene distribution of
// handover_sampler.h, HandoverProblem (core/include/dgcs/problem/handover_problem.h), the Rand
// reference, the diversity-ensuring sampling sequence and the solution picture. docs/handover.md.
//
// Modes. A grasp's mode is (k, a, s): the fingers close along object axis k (the face pair),
// the gripper approaches along the object axis a != k with sign s (the TCP's z axis, pointing
// into the object, is closest to s e_a: s = -1 on a = z is "from above" for an upright object).
// A handover mode is the pair (A's grasp, B's grasp), coded
//   code = grasp_code(A) * 18 + grasp_code(B),  grasp_code = (k * 3 + a) * 2 + [s > 0],
// in [0, 324). A problem admits the pairs where k is graspable and horizontal (x or y: the
// object stands upright at the pick and lies upright or flipped at the place, so fingers
// closing along its z come from a side, and the hand, 0.2 m long along the closing direction,
// reaches into the table: 0 of 14 such seeds were feasible; admitted only for an object that
// fits the gripper along z alone, which the sampler never makes), A does not come from
// below (the table is there at the pick), A does not reach around to the object's far side
// (its approach direction at the pick not more than 120 degrees off the direction from A's
// nominal base to the object), and the two grippers come from different sides (a, s).
#pragma once

#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

const TaskSpec& handover_task();

struct HandoverGrasp {
  int grasp_axis = 1;      // k: 0 x, 1 y, 2 z of the object
  int approach_axis = 2;   // a != k
  int approach_sign = -1;  // s
  int code() const { return (grasp_axis * 3 + approach_axis) * 2 + (approach_sign > 0 ? 1 : 0); }
  bool same_side(const HandoverGrasp& o) const { return approach_axis == o.approach_axis && approach_sign == o.approach_sign; }
};
struct HandoverMode {
  HandoverGrasp a, b;
  int code() const { return a.code() * 18 + b.code(); }
  std::string label() const;  // e.g. "A: grasp=y approach=-z  B: grasp=x approach=+y"
};
constexpr int kHandoverModeCodes = 324;
HandoverMode decode_handover_mode(int code);  // throws dgcs::Error outside [0, 324)
std::vector<HandoverMode> handover_modes(const HandoverProblem& problem);
HandoverMode classify_handover_mode(const HandoverProblem& problem, const double* x);
// A seed of the sequence (docs/handover.md) inside `mode`, drawn from rng.
std::vector<double> sample_handover_seed(const HandoverProblem& problem, const HandoverMode& mode, PhiloxStream& rng);
// The Rand seeder's reference (docs/handover.md).
std::vector<double> handover_reference(const HandoverProblem& problem);

}  // namespace dgcs
