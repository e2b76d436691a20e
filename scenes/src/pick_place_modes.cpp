#include "dgcs/scenes/pick_place_modes.h"

#include <algorithm>
#include <cmath>

#include "dgcs/error.h"
#include "scene_sampling.h"

namespace dgcs {

namespace {
const char kAxis[3] = {'x', 'y', 'z'};
Vec3d unit(int axis, double sign = 1) { return {axis == 0 ? sign : 0.0, axis == 1 ? sign : 0.0, axis == 2 ? sign : 0.0}; }
}  // namespace

std::string PickPlaceMode::label() const {
  return std::string("grasp=") + kAxis[grasp_axis] + " approach=" + (approach_sign > 0 ? "+" : "-") +
         kAxis[approach_axis] + (flipped ? " flipped" : " upright");
}

std::vector<PickPlaceMode> pick_place_modes(const PickPlaceProblem& problem) {
  std::vector<PickPlaceMode> modes;
  const auto& P = problem.params();
  for (int k = 0; k < 3; ++k) {
    if (!P.graspable[k]) continue;
    for (int a = 0; a < 3; ++a) {
      if (a == k) continue;
      for (int s : {-1, 1}) {
        if (a == 2 && s > 0) continue;  // from below
        for (bool flip : {false, true}) modes.push_back({k, a, s, flip});
      }
    }
  }
  return modes;
}

PickPlaceMode classify_pick_place_mode(const PickPlaceProblem& problem, const double* x) {
  const auto& P = problem.params();
  const Mat3d R_t = to_matrix(Quatd{x[10], x[11], x[12], x[13]});
  const Mat3d R_p = to_matrix(Quatd{x[3], x[4], x[5], x[6]});
  PickPlaceMode m;
  m.grasp_axis = pick_place::grasp_axis(P, R_t.col(1));
  if (m.grasp_axis < 0) m.grasp_axis = 0;
  const Vec3d a = R_t.col(2);
  int best = -1;
  for (int i = 0; i < 3; ++i)
    if (i != m.grasp_axis && (best < 0 || std::abs(a[i]) > std::abs(a[best]))) best = i;
  m.approach_axis = best;
  m.approach_sign = a[best] >= 0 ? 1 : -1;
  m.flipped = R_p.m[2][2] < 0;
  return m;
}

std::vector<double> sample_pick_place_seed(const PickPlaceProblem& problem, const PickPlaceMode& mode,
                                           PhiloxStream& rng) {
  const auto& P = problem.params();
  DGCS_CHECK(mode.grasp_axis >= 0 && mode.grasp_axis < 3 && P.graspable[mode.grasp_axis], "mode: the object does not fit the gripper on that axis");
  DGCS_CHECK(mode.approach_axis >= 0 && mode.approach_axis < 3 && mode.approach_axis != mode.grasp_axis,
             "mode: the approach axis must differ from the grasp axis");
  const double kPi = panda::kPi;
  std::vector<double> x(pick_place::kNumX);
  // p: the whole footprint in the goal region (place_in_goal), on the table; the draws as before
  // (two fractions, then the yaw), the centre's range shrunk by the footprint's extent along the
  // goal's axes at that yaw (0 when the footprint cannot fit: the centre at the goal's centre)
  const double fu = rng.uniform(-0.8, 0.8), fv = rng.uniform(-0.8, 0.8);
  const double yaw = rng.uniform(-kPi, kPi);
  const double yaw_goal = std::atan2(P.X_WG.R.m[1][0], P.X_WG.R.m[0][0]);
  const double cr = std::abs(std::cos(yaw - yaw_goal)), sr = std::abs(std::sin(yaw - yaw_goal));
  const double ex = cr * P.object_half.x + sr * P.object_half.y, ey = sr * P.object_half.x + cr * P.object_half.y;
  const double u = fu * std::max(0.0, P.goal_half[0] - ex), v = fv * std::max(0.0, P.goal_half[1] - ey);
  Vec3d pos = P.X_WG * Vec3d{u, v, 0.0};
  pos.z = P.table_top_z + P.object_half.z;
  Quatd q_p = quat_from_yaw(yaw);
  if (mode.flipped) q_p = q_p * quat_axis_angle(Vec3d{1, 0, 0}, kPi);
  // t: the grasp
  const int k = mode.grasp_axis, a = mode.approach_axis, b = 3 - k - a;
  const Vec3d y_G = unit(k, rng.uniform() < 0.5 ? -1.0 : 1.0);
  // the tilt about the closing axis U(-30, 30) degrees, clamped where the faces are too small for
  // the turned pad (finger_pad_max_tilt)
  const double max_tilt = mobile::finger_pad_max_tilt(std::min(P.object_half[a], P.object_half[b]), P.finger_pad_half);
  const Quatd tilt = quat_axis_angle(unit(k), std::clamp(rng.uniform(-kPi / 6, kPi / 6), -max_tilt, max_tilt));
  const Vec3d z_G = to_matrix(tilt) * unit(a, mode.approach_sign);
  const Vec3d x_G = cross(y_G, z_G);
  const Mat3d R_OG{{{x_G.x, y_G.x, z_G.x}, {x_G.y, y_G.y, z_G.y}, {x_G.z, y_G.z, z_G.z}}};
  Vec3d p_OG{0, 0, 0};
  // the TCP so that the whole finger pad is on the faces (grasp_on_face): at least the pad's reach
  // behind the entry face and inside the side edges
  const double ha = P.object_half[a], hb = P.object_half[b];
  const double reach_a = mobile::finger_pad_reach(R_OG, a, P.finger_pad_half);
  const double reach_b = mobile::finger_pad_reach(R_OG, b, P.finger_pad_half);
  const double depth = std::min(std::max(rng.uniform(0.008, 0.022), reach_a), ha);
  p_OG[a] = -mode.approach_sign * (ha - depth);
  p_OG[b] = rng.uniform(-1, 1) * std::max(0.0, hb - reach_b);
  const Quatd q_t = to_quat(R_OG);
  const Posed X_OG{R_OG, p_OG};
  // q1, q2: IK of the TCP at pick and place
  const Posed X_WP = pose_from(pos, q_p);
  const Posed targets[2] = {P.object_init.X_WB * X_OG, X_WP * X_OG};
  for (int c = 0; c < 2; ++c) scene_sampling::seed_ik(P.X_W_base, targets[c], rng, x.data() + 14 + 7 * c);
  x[0] = pos.x; x[1] = pos.y; x[2] = pos.z;
  x[3] = q_p.w; x[4] = q_p.x; x[5] = q_p.y; x[6] = q_p.z;
  x[7] = p_OG.x; x[8] = p_OG.y; x[9] = p_OG.z;
  x[10] = q_t.w; x[11] = q_t.x; x[12] = q_t.y; x[13] = q_t.z;
  return x;
}

}  // namespace dgcs
