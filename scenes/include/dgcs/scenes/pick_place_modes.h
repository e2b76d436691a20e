// The modes of a Pick-and-Place solution and a sampling sequence inside each (the "user-defined
// sampling sequence to ensure diversity" of section 6.2). Projection from random seeds favours
// some modes; choosing the mode first, then sampling inside it, reaches all of them.
//
// A mode is discrete: which pair of opposite faces the fingers are on (the grasp axis k), from
// which side the gripper comes (the object axis its approach direction, the TCP's z, is closest
// to, and its sign), and whether the object is placed upright or upside down. An approach from
// below (TCP z along the object's +z: the gripper pointing up under an upright object) is left
// out: the table is there at the pick.
//
// The sequence, per mode (the order of the paper's factorization p -> t -> q):
//   p   uniform in the goal region (centre within 80% of each half side), resting on the table,
//       yaw uniform in [-pi, pi), upright or flipped as the mode says;
//   t   fingers closing along +-e_k (sign uniform), approach along the mode's direction tilted
//       about e_k by U(-30, 30) degrees; the TCP midway between the faces, U(-1, 1) x the face's
//       usable half extent along the third axis, and 8-22 mm deep behind the entry face (the palm
//       must stay clear);
//   q1, q2  damped-least-squares IK of the TCP poses these give at pick and place, from the ready
//       pose and from random starts (the first that converges; else the closest).
// The seed then goes to the full projection, which decides feasibility.
#pragma once

#include <string>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/pick_place_problem.h"

namespace dgcs {

struct PickPlaceMode {
  int grasp_axis = 0;     // 0 x, 1 y, 2 z of the object: the fingers close along it
  int approach_axis = 2;  // the object axis the approach direction (TCP z) is closest to
  int approach_sign = -1; // the sign of the approach direction along that axis
  bool flipped = false;   // placed upside down
  std::string label() const;  // e.g. "grasp=y approach=-z upright"
  bool operator==(const PickPlaceMode& o) const {
    return grasp_axis == o.grasp_axis && approach_axis == o.approach_axis && approach_sign == o.approach_sign &&
           flipped == o.flipped;
  }
};

// Every mode the problem's object admits (graspable axes x approach directions x flip).
std::vector<PickPlaceMode> pick_place_modes(const PickPlaceProblem& problem);

// The mode a variable assignment x is in.
PickPlaceMode classify_pick_place_mode(const PickPlaceProblem& problem, const double* x);

// A seed of the sequence above inside `mode`, drawn from `rng`.
std::vector<double> sample_pick_place_seed(const PickPlaceProblem& problem, const PickPlaceMode& mode,
                                           PhiloxStream& rng);

}  // namespace dgcs
