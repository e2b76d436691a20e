// The Pick-and-Place task as a TaskSpec (scenes/include/dgcs/scenes/task.h): the sampler of
// pick_place_sampler.h, PickPlaceProblem, the Rand reference (pick_place_reference), the modes of
// pick_place_modes.h (coded as pick_place_mode_code) and the solution picture.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"

namespace dgcs {

const TaskSpec& pick_place_task();

// Mode codes of Pick-and-Place: ((grasp_axis * 3 + approach_axis) * 2 + [approach_sign > 0]) * 2
// + [flipped], in [0, 36) (the code a dataset's mode arrays hold; pick_place_task().mode_label
// gives its label).
int pick_place_mode_code(int grasp_axis, int approach_axis, int approach_sign, bool flipped);

// The Rand seeder's reference point of a Pick-and-Place problem (pick_place_task().reference_point):
//   p   the goal region's centre, resting upright on the table: position (goal centre x, y,
//       table top + half the object's height), orientation the goal frame's (z up);
//   t   a top grasp in the object's centre: the TCP's z axis pointing down the object's z axis,
//       the fingers closing along the object's y axis (its x axis when y does not fit the
//       gripper), the TCP on the object's z axis 15 mm below its top (at its centre when the
//       object is lower than 30 mm);
//   q1, q2  the Panda's "ready" pose (panda::kReady).
std::vector<double> pick_place_reference(const PickPlaceProblem& problem);

// n Rand seeds around pick_place_reference (rand_seeds of dgcs/projection/seeders.h).
std::vector<std::vector<double>> rand_seeds(const PickPlaceProblem& problem, std::uint64_t seed, int n,
                                            const RandSeederOptions& options = {});

}  // namespace dgcs
