#include "dgcs/scenes/solution_picture.h"

#include <algorithm>
#include <vector>

#include "dgcs/robot/panda.h"

namespace dgcs {

Rgb solution_color(int i) {
  static const Rgb palette[] = {{230, 140, 20}, {120, 60, 200}, {20, 160, 160}, {200, 40, 140}, {90, 150, 30}, {60, 90, 220}};
  return palette[i % 6];
}

void draw_pick_place_solution(ScenePicture& picture, const PickPlaceProblem& problem, const double* x, Rgb color) {
  const auto& P = problem.params();
  const Mat3d R_t = to_matrix(Quatd{x[10], x[11], x[12], x[13]});
  const int ka = std::max(0, pick_place::grasp_axis(P, R_t.col(1)));
  const double opening = 2 * P.object_half[ka];
  struct Disc { Vec3d c; double r; double alpha; };
  std::vector<Disc> discs;
  for (int c = 0; c < 2; ++c) {
    panda::Kinematics<double> k;
    forward_kinematics(x + 14 + 7 * c, static_cast<const double*>(nullptr), P.X_W_base, k);
    for (int s = 0; s < panda::kNumSpheres; ++s)
      discs.push_back({pick_place::sphere_world(P, k, s, opening), P.sphere_r[s], c == 0 ? 0.25 : 0.55});
  }
  std::sort(discs.begin(), discs.end(), [](const Disc& a, const Disc& b) { return a.c.z < b.c.z; });
  // the placed object under the arm
  const Posed X_WP = pose_from(Vec3d{x[0], x[1], x[2]}, Quatd{x[3], x[4], x[5], x[6]});
  picture.draw_box_top(X_WP, 2.0 * P.object_half, {40, 90, 230}, 0.8);
  for (const auto& d : discs) picture.draw_sphere_top(d.c, d.r, color, d.alpha);
  for (int c = 0; c < 2; ++c) {
    panda::Kinematics<double> k;
    forward_kinematics(x + 14 + 7 * c, static_cast<const double*>(nullptr), P.X_W_base, k);
    const Vec3d t = k.X_W[panda::kTcp].p;
    picture.draw_segment_top(t - Vec3d{0.012, 0, 0}, t + Vec3d{0.012, 0, 0}, {0, 0, 0}, 0.0);
    picture.draw_segment_top(t - Vec3d{0, 0.012, 0}, t + Vec3d{0, 0.012, 0}, {0, 0, 0}, 0.0);
  }
}

}  // namespace dgcs
