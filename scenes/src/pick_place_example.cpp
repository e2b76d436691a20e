#include "dgcs/scenes/pick_place_example.h"

#include "dgcs/robot/panda.h"

namespace dgcs {

namespace {
Posed tcp_pose(const double* q, const Posed& X_W_base) {
  panda::Kinematics<double> k;
  forward_kinematics(q, static_cast<const double*>(nullptr), X_W_base, k);
  return k.X_W[panda::kTcp];
}
}  // namespace

PickPlaceExample make_pick_place_example() {
  PickPlaceExample h;
  Scene& s = h.scene;
  s.task = "pick-place";
  s.seed = 0;
  // (the table centred at the origin, as the scene loader requires; before format version 2 the
  // whole example stood 0.05 m further along +x)
  s.table = {"table", {{0.0, 0.0, -0.025}, {1, 0, 0, 0}}, {0.8, 1.6, 0.05}};
  const Vec3d obj_size{0.05, 0.04, 0.08};
  const double hz = obj_size.z / 2;
  const double tcp_depth = 0.015;  // the TCP below the object's top
  const std::vector<double> q1(panda::kReady, panda::kReady + panda::kArmDof);
  const Posed tcp0 = tcp_pose(q1.data(), Posed::identity());
  const double base_z = (2 * hz - tcp_depth) - tcp0.p.z;
  s.robots = {{"panda", "panda", {{-0.55, 0.0, base_z}, {1, 0, 0, 0}}, false}};
  const Posed X_W_base = s.robots[0].base.to_pose();
  // X_OG: rotation pi about y (TCP z = -object z, TCP y = object y), TCP at (0, 0, hz - depth)
  const Quatd q_OG{0, 0, 1, 0};
  const Vec3d p_OG{0, 0, hz - tcp_depth};
  const Posed X_OG = pose_from(p_OG, q_OG);
  std::vector<double> q2 = q1;
  q2[0] += 0.6;
  const Posed X_WO = tcp_pose(q1.data(), X_W_base) * inverse(X_OG);
  const Posed X_WP = tcp_pose(q2.data(), X_W_base) * inverse(X_OG);
  s.objects = {{"object", {X_WO.p, to_quat(X_WO.R)}, obj_size}};
  s.goals = {{{{X_WP.p.x + 0.01, X_WP.p.y - 0.01, 0.0}, quat_from_yaw(0.3)}, {0.15, 0.12}}};
  s.obstacles = {{"obstacle_0", {{0.20, -0.45, 0.1}, quat_from_yaw(0.4)}, {0.08, 0.1, 0.2}},
                 {"obstacle_1", {{0.30, 0.0, 0.05}, quat_from_yaw(-0.2)}, {0.06, 0.06, 0.1}},
                 {"obstacle_2", {{-0.20, -0.5, 0.125}, quat_from_yaw(1.0)}, {0.1, 0.05, 0.25}}};
  const Quatd q_WP = to_quat(X_WP.R);
  h.x = {X_WP.p.x, X_WP.p.y, X_WP.p.z, q_WP.w, q_WP.x, q_WP.y, q_WP.z,
         p_OG.x,   p_OG.y,   p_OG.z,   q_OG.w, q_OG.x, q_OG.y, q_OG.z};
  h.x.insert(h.x.end(), q1.begin(), q1.end());
  h.x.insert(h.x.end(), q2.begin(), q2.end());
  return h;
}

}  // namespace dgcs
