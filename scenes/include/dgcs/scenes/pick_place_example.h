// A hand-made Pick-and-Place scene with a known exact solution: a sanity check for users
// (`dgcs example`) and a fixture for the tests.
//
// q1 is the Panda's ready pose, q2 the same with joint 1 turned by 0.6 rad; a top grasp (TCP z
// down, fingers closing along the object's y axis, TCP 15 mm below the object's top). The arm
// stands beside the table, low enough that the ready pose's TCP is at the grasp height; the
// object is put where the TCP is, the goal region around where it goes.
#pragma once

#include <vector>

#include "dgcs/scene.h"

namespace dgcs {

struct PickPlaceExample {
  Scene scene;
  std::vector<double> x;  // 28 values: p, t, q1, q2 (see pick_place_eval.h)
};

PickPlaceExample make_pick_place_example();

}  // namespace dgcs
