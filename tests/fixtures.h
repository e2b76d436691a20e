// Shared test fixtures: a hand-made Pick-and-Place scene with a known exact solution, and
// random points in the variable space.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "dgcs/math/philox.h"
#include "dgcs/problem/pick_place_eval.h"
#include "dgcs/robot/panda.h"
#include "dgcs/scene.h"
#include "dgcs/scenes/pick_place_example.h"

namespace dgcs::test {

// The hand-built solution (scenes/pick_place_example.h).
using HandMade = PickPlaceExample;
inline HandMade hand_made_pick_place() { return make_pick_place_example(); }

// A random unit quaternion (uniform on SO(3)).
inline Quatd random_quat(PhiloxStream& rng) {
  Quatd q{rng.normal(), rng.normal(), rng.normal(), rng.normal()};
  return normalized(q);
}

// A random point of the Pick-and-Place variable space: p near the goal, t near the object,
// joints uniform within their limits (shrunk by `limit_inset`), quaternions slightly off unit.
inline std::vector<double> random_pick_place_x(PhiloxStream& rng, const Scene& s, double limit_inset = 0.0) {
  std::vector<double> x(pick_place::kNumX);
  const Vec3d g = s.goals[0].pose.position;
  x[0] = g.x + rng.uniform(-0.1, 0.1);
  x[1] = g.y + rng.uniform(-0.1, 0.1);
  x[2] = rng.uniform(0.0, 0.1);
  Quatd q = random_quat(rng);
  const double sc = rng.uniform(0.9, 1.1);
  x[3] = sc * q.w; x[4] = sc * q.x; x[5] = sc * q.y; x[6] = sc * q.z;
  for (int i = 0; i < 3; ++i) x[7 + i] = rng.uniform(-0.05, 0.05);
  q = random_quat(rng);
  x[10] = q.w; x[11] = q.x; x[12] = q.y; x[13] = q.z;
  for (int r = 0; r < 2; ++r)
    for (int i = 0; i < 7; ++i)
      x[14 + 7 * r + i] = rng.uniform(panda::kJointLower[i] + limit_inset, panda::kJointUpper[i] - limit_inset);
  return x;
}

}  // namespace dgcs::test
