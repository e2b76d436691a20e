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

namespace dgcs::test {

// The hand-built solution: q1 = the ready pose, q2 = q1 with joint 1 turned by 0.6 rad, a top
// grasp (TCP z down, fingers closing along the object's y axis, TCP 15 mm below the object's
// top). The robot's base stands beside the table, low enough that the ready pose's TCP is at
// the grasp height; the object is put where the TCP is, the goal region where it goes.
struct HandMade {
  Scene scene;
  std::vector<double> x;  // 28 values: p, t, q1, q2
};

inline Posed tcp_pose(const double* q, const Posed& X_W_base) {
  panda::Kinematics<double> k;
  forward_kinematics(q, static_cast<const double*>(nullptr), X_W_base, k);
  return k.X_W[panda::kTcp];
}

inline HandMade hand_made_pick_place() {
  HandMade h;
  Scene& s = h.scene;
  s.task = "pick-place";
  s.seed = 0;
  s.table = {"table", {{0.05, 0.0, -0.025}, {1, 0, 0, 0}}, {0.8, 1.6, 0.05}};
  const Vec3d obj_size{0.05, 0.04, 0.08};
  const double hz = obj_size.z / 2;
  const double tcp_depth = 0.015;  // the TCP below the object's top
  const double q_ready[7] = {panda::kReady[0], panda::kReady[1], panda::kReady[2], panda::kReady[3],
                             panda::kReady[4], panda::kReady[5], panda::kReady[6]};
  const Posed tcp0 = tcp_pose(q_ready, Posed::identity());
  const double base_z = (2 * hz - tcp_depth) - tcp0.p.z;
  s.robots = {{"panda", "panda", {{-0.5, 0.0, base_z}, {1, 0, 0, 0}}, false}};
  const Posed X_W_base = s.robots[0].base.to_pose();
  // grasp: X_OG = rotation pi about y (TCP z = -object z, TCP y = object y), TCP at (0, 0, hz - depth)
  const Quatd q_OG{0, 0, 1, 0};
  const Vec3d p_OG{0, 0, hz - tcp_depth};
  const Posed X_OG = pose_from(p_OG, q_OG);
  std::vector<double> q1(q_ready, q_ready + 7), q2 = q1;
  q2[0] += 0.6;
  const Posed X_WO = tcp_pose(q1.data(), X_W_base) * inverse(X_OG);
  const Posed X_WP = tcp_pose(q2.data(), X_W_base) * inverse(X_OG);
  s.objects = {{"object", {X_WO.p, to_quat(X_WO.R)}, obj_size}};
  s.goals = {{{{X_WP.p.x + 0.01, X_WP.p.y - 0.01, 0.0}, quat_from_yaw(0.3)}, {0.15, 0.12}}};
  s.obstacles = {{"obstacle_0", {{0.25, -0.45, 0.1}, quat_from_yaw(0.4)}, {0.08, 0.1, 0.2}},
                 {"obstacle_1", {{0.35, 0.0, 0.05}, quat_from_yaw(-0.2)}, {0.06, 0.06, 0.1}},
                 {"obstacle_2", {{-0.15, -0.5, 0.125}, quat_from_yaw(1.0)}, {0.1, 0.05, 0.25}}};
  const Quatd q_WP = to_quat(X_WP.R);
  h.x = {X_WP.p.x, X_WP.p.y, X_WP.p.z, q_WP.w, q_WP.x, q_WP.y, q_WP.z,
         p_OG.x,   p_OG.y,   p_OG.z,   q_OG.w, q_OG.x, q_OG.y, q_OG.z};
  h.x.insert(h.x.end(), q1.begin(), q1.end());
  h.x.insert(h.x.end(), q2.begin(), q2.end());
  return h;
}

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
