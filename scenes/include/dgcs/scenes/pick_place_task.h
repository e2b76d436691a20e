// The Pick-and-Place task as a TaskSpec (scenes/include/dgcs/scenes/task.h): the sampler of
// pick_place_sampler.h, PickPlaceProblem, the Rand reference of seeders.h, the modes of
// pick_place_modes.h (coded as pick_place_mode_code) and the solution picture.
#pragma once

#include <string>

#include "dgcs/scenes/task.h"

namespace dgcs {

const TaskSpec& pick_place_task();

// Mode codes of Pick-and-Place: ((grasp_axis * 3 + approach_axis) * 2 + [approach_sign > 0]) * 2
// + [flipped], in [0, 36) (the code a dataset's mode arrays hold; pick_place_task().mode_label
// gives its label).
int pick_place_mode_code(int grasp_axis, int approach_axis, int approach_sign, bool flipped);

}  // namespace dgcs
