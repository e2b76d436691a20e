#include "dgcs/scenes/handover_task.h"

#include <algorithm>
#include <cmath>

#include "dgcs/error.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/scene_picture.h"
#include "scene_sampling.h"

namespace dgcs {

namespace ho = handover;

namespace {

const double kPi = panda::kPi;
const char kAxis[3] = {'x', 'y', 'z'};

Vec3d unit(int axis, double sign = 1) { return {axis == 0 ? sign : 0.0, axis == 1 ? sign : 0.0, axis == 2 ? sign : 0.0}; }
// v / |v|, or `fallback` (a unit vector) where v is too short to have a direction: a nominal base
// on the object or on the handover point, both bases on one spot (a hand-made scene).
Vec3d normalized3(Vec3d v, Vec3d fallback) {
  const double n = norm(v);
  return n > 1e-9 ? (1.0 / n) * v : fallback;
}
// The horizontal unit vector of a yaw.
Vec3d heading(double yaw) { return {std::cos(yaw), std::sin(yaw), 0.0}; }
Mat3d from_columns(Vec3d a, Vec3d b, Vec3d c) { return {{{a.x, b.x, c.x}, {a.y, b.y, c.y}, {a.z, b.z, c.z}}}; }

std::string grasp_label(const HandoverGrasp& g) {
  return std::string("grasp=") + kAxis[g.grasp_axis] + " approach=" + (g.approach_sign > 0 ? "+" : "-") + kAxis[g.approach_axis];
}

const HandoverProblem& as_handover(const Problem& problem) {
  const auto* h = dynamic_cast<const HandoverProblem*>(&problem);
  if (!h) throw Error("handover: the problem is a '" + problem.task() + "' problem");
  return *h;
}

void put(std::vector<double>& x, int var, const double* v) {
  std::copy(v, v + ho::var_size(var), x.begin() + ho::var_offset(var));
}
void put_pose(std::vector<double>& x, int var, const Vec3d& p, const Quatd& q) {
  const double v[7] = {p.x, p.y, p.z, q.w, q.x, q.y, q.z};
  put(x, var, v);
}
Posed pose_of(const double* v) { return pose_from(Vec3d{v[0], v[1], v[2]}, Quatd{v[3], v[4], v[5], v[6]}); }
Posed base_pose(const ho::Params<double>& P, int robot, const double* r) {
  return Posed{rot_z(r[2]), {r[0], r[1], 0.0}} * P.arm[robot].X_mount;
}

// The grasp X_OG of a mode: fingers closing along +-e_k, approach s e_a tilted about e_k by
// `tilt`, the TCP `depth` behind the entry face, at `offset` (in [-1, 1] of the usable half
// extent) along the third axis.
Posed grasp_pose(const ho::Params<double>& P, const HandoverGrasp& g, double closing_sign, double tilt, double depth,
                 double offset) {
  const int k = g.grasp_axis, a = g.approach_axis, b = 3 - k - a;
  const Vec3d y_G = unit(k, closing_sign);
  // the tilt clamped where the faces are too small for the turned pad (finger_pad_max_tilt)
  const double max_tilt = mobile::finger_pad_max_tilt(std::min(P.object.half[a], P.object.half[b]), P.finger_pad_half);
  tilt = std::clamp(tilt, -max_tilt, max_tilt);
  const Vec3d z_G = to_matrix(quat_axis_angle(unit(k), tilt)) * unit(a, g.approach_sign);
  const Vec3d x_G = cross(y_G, z_G);
  const Mat3d R = from_columns(x_G, y_G, z_G);
  // the whole finger pad on the faces (grasp_on_face): depth at least the pad's reach along a,
  // the offset inside the side edges by its reach along b
  Vec3d p{0, 0, 0};
  const double ha = P.object.half[a], hb = P.object.half[b];
  const double reach_a = mobile::finger_pad_reach(R, a, P.finger_pad_half);
  const double reach_b = mobile::finger_pad_reach(R, b, P.finger_pad_half);
  p[a] = -g.approach_sign * (ha - std::min(std::max(depth, reach_a), ha));
  p[b] = offset * std::max(0.0, hb - reach_b);
  return Posed{R, p};
}

// The object axis (not k) closest to the TCP's z axis, and its sign.
HandoverGrasp classify_grasp(const ho::Params<double>& P, const double* t) {
  HandoverGrasp g;
  g.grasp_axis = mobile::grasp_axis(P.object, t);
  const Vec3d z = to_matrix(Quatd{t[3], t[4], t[5], t[6]}).col(2);
  int best = -1;
  for (int i = 0; i < 3; ++i)
    if (i != g.grasp_axis && (best < 0 || std::abs(z[i]) > std::abs(z[best]))) best = i;
  g.approach_axis = best;
  g.approach_sign = z[best] >= 0 ? 1 : -1;
  return g;
}

}  // namespace

std::string HandoverMode::label() const { return "A: " + grasp_label(a) + "  B: " + grasp_label(b); }

HandoverMode decode_handover_mode(int code) {
  DGCS_CHECK(code >= 0 && code < kHandoverModeCodes, "handover: mode code out of range");
  auto grasp = [](int c) {
    HandoverGrasp g;
    g.approach_sign = c % 2 ? 1 : -1;
    g.approach_axis = (c / 2) % 3;
    g.grasp_axis = c / 6;
    return g;
  };
  return {grasp(code / 18), grasp(code % 18)};
}

std::vector<HandoverMode> handover_modes(const HandoverProblem& problem) {
  const auto& P = problem.params();
  // the direction from A's nominal base to the object, in the object's frame
  const Vec3d obj = P.object_init.X_WB.p;
  const double* rA = problem.nominal_base(0);
  // (A's heading where the object stands at A's nominal x, y)
  const Vec3d to_obj =
      mul_transpose(P.object_init.X_WB.R, normalized3(Vec3d{obj.x - rA[0], obj.y - rA[1], 0.0}, heading(rA[2])));
  std::vector<HandoverGrasp> grasps;
  // closing along the object's z only where neither x nor y fits (see handover_task.h; the
  // problem refuses such objects and drops z from the graspable axes otherwise, so this agrees)
  const bool horizontal = P.object.graspable[0] || P.object.graspable[1];
  for (int k = 0; k < 3; ++k) {
    if (!P.object.graspable[k] || (k == 2 && horizontal)) continue;
    for (int a = 0; a < 3; ++a) {
      if (a == k) continue;
      for (int s : {-1, 1}) grasps.push_back({k, a, s});
    }
  }
  std::vector<HandoverMode> modes;
  for (const HandoverGrasp& ga : grasps) {
    if (ga.approach_axis == 2 && ga.approach_sign > 0) continue;                    // from below at the pick
    if (dot(unit(ga.approach_axis, ga.approach_sign), to_obj) < -0.5) continue;  // from the far side
    for (const HandoverGrasp& gb : grasps)
      if (!ga.same_side(gb)) modes.push_back({ga, gb});
  }
  return modes;
}

HandoverMode classify_handover_mode(const HandoverProblem& problem, const double* x) {
  const auto& P = problem.params();
  return {classify_grasp(P, x + ho::var_offset(ho::kTa)), classify_grasp(P, x + ho::var_offset(ho::kTb))};
}

std::vector<double> sample_handover_seed(const HandoverProblem& problem, const HandoverMode& mode, PhiloxStream& rng) {
  const auto& P = problem.params();
  for (const HandoverGrasp* g : {&mode.a, &mode.b})
    DGCS_CHECK(g->grasp_axis >= 0 && g->grasp_axis < 3 && P.object.graspable[g->grasp_axis] && g->approach_axis >= 0 &&
                   g->approach_axis < 3 && g->approach_axis != g->grasp_axis,
               "handover mode: the object does not fit the gripper on that axis, or approach axis == grasp axis");
  std::vector<double> x(ho::kNumX, 0.0);
  const Vec3d obj = P.object_init.X_WB.p;
  const Vec3d zW{0, 0, 1};
  const double* nomA = problem.nominal_base(0);
  const double* nomB = problem.nominal_base(1);
  const Vec3d d_a = unit(mode.a.approach_axis, mode.a.approach_sign);  // approach directions, object frame
  const Vec3d d_b = unit(mode.b.approach_axis, mode.b.approach_sign);
  const bool b_vertical = mode.b.approach_axis == 2;

  // 1. p: the whole footprint in the goal region (place_in_goal), resting on the table; flipped
  //    when B grasps from the object's bottom, 25 % of the time when B comes from a side; yaw:
  //    B's approach from B's side (horizontal approach: the direction from B's nominal base to
  //    the goal's centre), else uniform. The draws: two fractions fu, fv in (-0.8, 0.8), the
  //    flip, the yaw; the centre at (fu, fv) times the goal's half sides shrunk by the
  //    footprint's extent along the goal's axes at that yaw (0 when it cannot fit: the centre
  //    at the goal's centre), as in Pick-and-Place.
  const double fu = rng.uniform(-0.8, 0.8), fv = rng.uniform(-0.8, 0.8);
  const bool flipped = b_vertical ? mode.b.approach_sign > 0 : rng.uniform() < 0.25;
  const Quatd q_flip = flipped ? quat_axis_angle(unit(0), kPi) : Quatd::identity();
  double yaw_p;
  if (b_vertical) {
    yaw_p = rng.uniform(-kPi, kPi);
  } else {
    const Vec3d d = to_matrix(q_flip) * d_b;  // horizontal in the world after the flip
    const double want = std::atan2(P.X_WG.p.y - nomB[1], P.X_WG.p.x - nomB[0]) + rng.uniform(-kPi / 4, kPi / 4);
    yaw_p = want - std::atan2(d.y, d.x);
  }
  const Quatd q_p = quat_from_yaw(yaw_p) * q_flip;
  // the footprint's half extents along the goal's axes (a flip about x keeps the rectangle)
  const double yaw_goal = std::atan2(P.X_WG.R.m[1][0], P.X_WG.R.m[0][0]);
  const double cr = std::abs(std::cos(yaw_p - yaw_goal)), sr = std::abs(std::sin(yaw_p - yaw_goal));
  const double ex = cr * P.object.half.x + sr * P.object.half.y, ey = sr * P.object.half.x + cr * P.object.half.y;
  const Vec3d gp = P.X_WG * Vec3d{fu * std::max(0.0, P.goal_half[0] - ex), fv * std::max(0.0, P.goal_half[1] - ey), 0.0};
  const Vec3d pos_p{gp.x, gp.y, P.table_top_z + P.object.half.z};

  // 2. p_h: above the table between the object and the goal, z 0.25-0.45 m above the top;
  //    oriented so that A's approach comes from A's side, B's from B's side: opposite
  //    approaches on the line between the robots (tilted down by U(0, 25) degrees, turned about
  //    it at random); perpendicular ones both from above, 45 degrees off the vertical.
  const Vec3d pos_h{rng.uniform(-0.1, 0.1), (obj.y + pos_p.y) / 2 + rng.uniform(-0.1, 0.1),
                    P.table_top_z + rng.uniform(0.25, 0.45)};
  //    (A nominal base on p_h: its heading stands in for the direction, likewise B's)
  const Vec3d u_a = normalized3(Vec3d{pos_h.x - nomA[0], pos_h.y - nomA[1], 0.0}, heading(nomA[2]));
  const Vec3d u_b = normalized3(Vec3d{pos_h.x - nomB[0], pos_h.y - nomB[1], 0.0}, heading(nomB[2]));
  Mat3d R_h;
  if (dot(d_a, d_b) < -0.5) {  // opposite sides
    const double tilt = rng.uniform(0.0, 25.0) * kPi / 180;
    const Vec3d w_a = normalized3(std::cos(tilt) * u_a - std::sin(tilt) * zW, u_a);
    const Vec3d side0 = normalized3(cross(zW, u_a), Vec3d{1, 0, 0});
    const Vec3d up0 = cross(w_a, side0);
    const double psi = rng.uniform(-kPi, kPi);
    const Vec3d w_e = std::cos(psi) * side0 + std::sin(psi) * up0;  // a unit vector normal to w_a
    const Vec3d e = unit(mode.a.grasp_axis);  // A's closing axis: normal to d_a
    R_h = from_columns(w_a, w_e, cross(w_a, w_e)) * transpose(from_columns(d_a, e, cross(d_a, e)));
  } else {  // perpendicular
    const double c = std::sqrt(0.5);
    const Vec3d w_a = normalized3(c * u_a - c * zW, -1.0 * zW);
    Vec3d w_b = c * u_b - c * zW;
    // B coming from A's direction (B's nominal base on A's, or in line with it): w_b would be
    // w_a; the horizontal normal to w_a stands in
    w_b = normalized3(w_b - dot(w_b, w_a) * w_a, normalized3(cross(zW, w_a), Vec3d{1, 0, 0}));
    R_h = from_columns(w_a, w_b, cross(w_a, w_b)) * transpose(from_columns(d_a, d_b, cross(d_a, d_b)));
  }
  const Quatd q_h = to_quat(R_h);

  // 3. r_a, r_b: on their nominal sides of the table, 0.27-0.35 m out from the long edge,
  //    y between the object (goal) and the handover point; facing the middle of the two
  //    targets, +- 0.3 rad; then clamped into 90 % of the base box around the nominal pose
  //    (the yaw first shifted by 2 pi next to the nominal yaw).
  const double edge = P.table.half_size.x;
  const double box_xy = 0.9 * problem.options().base_box_xy, box_yaw = 0.9 * problem.options().base_box_yaw;
  double r[2][3];
  for (int i = 0; i < 2; ++i) {
    const double* nom = problem.nominal_base(i);
    const double side = nom[0] >= P.table.X_WB.p.x ? 1.0 : -1.0;
    const Vec3d first = i == 0 ? obj : pos_p;
    r[i][0] = P.table.X_WB.p.x + side * (edge + rng.uniform(0.27, 0.35));
    r[i][1] = first.y + rng.uniform(0.2, 0.6) * (pos_h.y - first.y);
    const Vec3d mid = 0.5 * (first + pos_h);
    r[i][2] = std::atan2(mid.y - r[i][1], mid.x - r[i][0]) + rng.uniform(-0.3, 0.3);
    for (int k = 0; k < 2; ++k) r[i][k] = std::clamp(r[i][k], nom[k] - box_xy, nom[k] + box_xy);
    r[i][2] = std::clamp(mobile::wrap_yaw_near(r[i][2], nom[2]), nom[2] - box_yaw, nom[2] + box_yaw);
  }

  // 4. t_a, t_b: the modes' grasps (closing sign uniform, tilt about the closing axis
  //    U(-30, 30) degrees, 8-22 mm deep); along the third axis uniform over the face, or in the
  //    upper half when that axis is the object's vertical at the pick (A) or place (B) and the
  //    gripper comes from a side (the palm stays off the table).
  Posed X_OG[2];
  for (int i = 0; i < 2; ++i) {
    const HandoverGrasp& g = i == 0 ? mode.a : mode.b;
    const double closing = rng.uniform() < 0.5 ? -1.0 : 1.0;
    const double tilt = rng.uniform(-kPi / 6, kPi / 6);
    const double depth = rng.uniform(0.008, 0.022);
    double offset = rng.uniform(-1.0, 1.0);
    if (3 - g.grasp_axis - g.approach_axis == 2) {
      const double up = (i == 1 && flipped) ? -1.0 : 1.0;
      offset = up * std::abs(offset);
    }
    X_OG[i] = grasp_pose(P, g, closing, tilt, depth, offset);
  }

  // 5. q: IK of the four TCP poses from the bases
  const Posed X_WH = pose_from(pos_h, q_h), X_WP = pose_from(pos_p, q_p);
  double q[4][7];
  scene_sampling::seed_ik(base_pose(P, 0, r[0]), P.object_init.X_WB * X_OG[0], rng, q[0]);
  scene_sampling::seed_ik(base_pose(P, 0, r[0]), X_WH * X_OG[0], rng, q[1]);
  scene_sampling::seed_ik(base_pose(P, 1, r[1]), X_WH * X_OG[1], rng, q[2]);
  scene_sampling::seed_ik(base_pose(P, 1, r[1]), X_WP * X_OG[1], rng, q[3]);

  put_pose(x, ho::kPh, pos_h, q_h);
  put_pose(x, ho::kP, pos_p, q_p);
  put(x, ho::kRa, r[0]);
  put(x, ho::kRb, r[1]);
  put_pose(x, ho::kTa, X_OG[0].p, to_quat(X_OG[0].R));
  put_pose(x, ho::kTb, X_OG[1].p, to_quat(X_OG[1].R));
  put(x, ho::kQa1, q[0]);
  put(x, ho::kQa2, q[1]);
  put(x, ho::kQb2, q[2]);
  put(x, ho::kQb3, q[3]);
  return x;
}

std::vector<double> handover_reference(const HandoverProblem& problem) {
  const auto& P = problem.params();
  std::vector<double> x(ho::kNumX, 0.0);
  const Vec3d obj = P.object_init.X_WB.p, goal = P.X_WG.p;
  // p_h: between object and goal, 0.35 m above the table, unrotated; p: the goal's centre
  put_pose(x, ho::kPh, Vec3d{0.5 * (obj.x + goal.x), 0.5 * (obj.y + goal.y), P.table_top_z + 0.35}, Quatd::identity());
  put_pose(x, ho::kP, Vec3d{goal.x, goal.y, P.table_top_z + P.object.half.z}, to_quat(P.X_WG.R));
  put(x, ho::kRa, problem.nominal_base(0));
  put(x, ho::kRb, problem.nominal_base(1));
  // t_a: a top grasp 15 mm below the top, fingers on y when it fits, else x; where only z fits,
  // from the object's -x side (towards A), 15 mm deep. t_b: from the object's +x side (towards
  // B at the handover when p_h is unrotated), 15 mm deep; fingers on y, else z, else x (then
  // from +y). Both close along a graspable axis. (The problem drops z when x or y fits and
  // refuses objects that fit on z alone: the z branches are not taken; kept for safety.)
  const int ka = P.object.graspable[1] ? 1 : (P.object.graspable[0] ? 0 : 2);
  const Posed ta = ka == 2 ? grasp_pose(P, {2, 0, 1}, 1.0, 0.0, 0.015, 0.0) : grasp_pose(P, {ka, 2, -1}, 1.0, 0.0, 0.015, 0.0);
  const int kb = P.object.graspable[1] ? 1 : (P.object.graspable[2] ? 2 : 0);
  const Posed tb = kb == 0 ? grasp_pose(P, {0, 1, -1}, 1.0, 0.0, 0.015, 0.0) : grasp_pose(P, {kb, 0, -1}, 1.0, 0.0, 0.015, 0.0);
  put_pose(x, ho::kTa, ta.p, to_quat(ta.R));
  put_pose(x, ho::kTb, tb.p, to_quat(tb.R));
  for (int v : {ho::kQa1, ho::kQa2, ho::kQb2, ho::kQb3}) put(x, v, panda::kReady);
  return x;
}

namespace {

class HandoverTask final : public TaskSpec {
 public:
  std::string name() const override { return "handover"; }
  std::string summary() const override {
    return "two mobile Pandas: A picks a box, hands it over to B, B places it in a goal region";
  }
  using TaskSpec::sample_scene;
  Scene draw_scene(std::uint64_t seed, Difficulty difficulty, int draw) const override {
    if (difficulty == Difficulty::kEasy) {
      DGCS_CHECK(draw == 0, "handover: the easy preset has one draw per seed");
      return sample_handover_scene(seed);
    }
    return draw_hard_handover_scene(seed, draw);
  }
  std::unique_ptr<Problem> make_problem(const Scene& scene) const override {
    return std::make_unique<HandoverProblem>(scene);
  }
  std::vector<double> reference_point(const Problem& problem) const override {
    return handover_reference(as_handover(problem));
  }
  int num_mode_codes() const override { return kHandoverModeCodes; }
  std::string label_of_mode(int code) const override { return decode_handover_mode(code).label(); }
  std::vector<int> modes(const Problem& problem) const override {
    std::vector<int> codes;
    for (const HandoverMode& m : handover_modes(as_handover(problem))) codes.push_back(m.code());
    return codes;
  }
  std::vector<double> mode_seed(const Problem& problem, int code, PhiloxStream& rng) const override {
    return sample_handover_seed(as_handover(problem), decode_handover_mode(code), rng);
  }
  int classify_mode(const Problem& problem, const double* x) const override {
    return classify_handover_mode(as_handover(problem), x).code();
  }
  std::string solution_legend() const override { return "A pick, B place faint; handover strong"; }
  void draw_solution(ScenePicture& picture, const Problem& problem, const double* x, Rgb color) const override {
    const auto& P = as_handover(problem).params();
    const double* X[ho::kNumVars];
    for (int v = 0; v < ho::kNumVars; ++v) X[v] = x + ho::var_offset(v);
    const double open[2] = {ho::grasp_opening(P, X[ho::kTa]), ho::grasp_opening(P, X[ho::kTb])};
    // the keyframes: A at the pick (faint), both at the handover (strong), B at the place (faint)
    struct Key { int robot, r, q; double alpha; };
    const Key keys[4] = {{0, ho::kRa, ho::kQa1, 0.25}, {0, ho::kRa, ho::kQa2, 0.55}, {1, ho::kRb, ho::kQb2, 0.55},
                         {1, ho::kRb, ho::kQb3, 0.25}};
    struct Disc { Vec3d c; double r, alpha; Rgb color; };
    std::vector<Disc> discs;
    const Rgb color_b{std::uint8_t(color.r * 3 / 5), std::uint8_t(color.g * 3 / 5), std::uint8_t(color.b * 3 / 5)};
    Vec3d tcp[4];
    for (int i = 0; i < 4; ++i) {
      const Key& k = keys[i];
      panda::Kinematics<double> kin;
      mobile::mobile_fk(P.arm[k.robot], X[k.r], X[k.q], kin);
      for (int s = 0; s < panda::kNumSpheres; ++s)
        discs.push_back({mobile::arm_sphere_world(P.arm[k.robot], kin, s, open[k.robot]), P.arm[k.robot].sphere_r[s],
                         k.alpha, k.robot == 0 ? color : color_b});
      tcp[i] = kin.X_W[panda::kTcp].p;
    }
    std::sort(discs.begin(), discs.end(), [](const Disc& a, const Disc& b) { return a.c.z < b.c.z; });
    // the bases' footprints, the placed object and the object at the handover under the arms
    for (int a = 0; a < 2; ++a) {
      const double* r = X[a == 0 ? ho::kRa : ho::kRb];
      picture.draw_sphere_top(Vec3d{r[0], r[1], 0.0}, P.base_radius, a == 0 ? color : color_b, 0.2);
      const Vec3d heading{r[0] + 0.2 * std::cos(r[2]), r[1] + 0.2 * std::sin(r[2]), 0.0};
      picture.draw_segment_top(Vec3d{r[0], r[1], 0.0}, heading, {0, 0, 0}, 0.0);
    }
    const Vec3d size = 2.0 * P.object.half;
    // in the solution's colour: which solution a placed box belongs to, and not the initial pose
    picture.draw_box_top(pose_of(X[ho::kP]), size, color, 0.9);
    picture.draw_box_top(pose_of(X[ho::kPh]), size, color, 0.6);
    for (const auto& d : discs) picture.draw_sphere_top(d.c, d.r, d.color, d.alpha);
    for (const Vec3d& t : tcp) {
      picture.draw_segment_top(t - Vec3d{0.012, 0, 0}, t + Vec3d{0.012, 0, 0}, {0, 0, 0}, 0.0);
      picture.draw_segment_top(t - Vec3d{0, 0.012, 0}, t + Vec3d{0, 0.012, 0}, {0, 0, 0}, 0.0);
    }
  }
};

}  // namespace

const TaskSpec& handover_task() {
  static const HandoverTask task;
  return task;
}

}  // namespace dgcs
