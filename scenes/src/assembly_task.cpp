#include "dgcs/scenes/assembly_task.h"

#include <algorithm>
#include <cmath>

#include "dgcs/error.h"
#include "dgcs/robot/panda.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/scene_picture.h"
#include "scene_sampling.h"

namespace dgcs {

namespace as = assembly;

namespace {

constexpr double kPi = panda::kPi;
constexpr double kDeg = kPi / 180;
const char kAxis[3] = {'x', 'y', 'z'};

Vec3d unit(int axis, double sign = 1) { return {axis == 0 ? sign : 0.0, axis == 1 ? sign : 0.0, axis == 2 ? sign : 0.0}; }

const AssemblyProblem& as_assembly(const Problem& problem) {
  const auto* p = dynamic_cast<const AssemblyProblem*>(&problem);
  if (!p) throw Error("assembly: the problem is a '" + problem.task() + "' problem");
  return *p;
}

int grasp_code(const AssemblyGrasp& g) {
  const int other0 = g.grasp_axis == 0 ? 1 : 0;  // the two axes other than the grasp axis, ascending
  return g.grasp_axis * 4 + (g.approach_axis == other0 ? 0 : 2) + (g.approach_sign > 0 ? 1 : 0);
}
AssemblyGrasp grasp_of_code(int c) {
  AssemblyGrasp g;
  g.grasp_axis = c / 4;
  const int other0 = g.grasp_axis == 0 ? 1 : 0, other1 = g.grasp_axis == 2 ? 1 : 2;
  g.approach_axis = (c / 2) % 2 ? other1 : other0;
  g.approach_sign = c % 2 ? 1 : -1;
  return g;
}
std::string grasp_label(const AssemblyGrasp& g) {
  return std::string("grasp=") + kAxis[g.grasp_axis] + " approach=" + (g.approach_sign > 0 ? "+" : "-") +
         kAxis[g.approach_axis];
}

// The graspable axis closest to the closing direction g (0 when none fits).
int closing_axis(const mobile::ObjectGeom<double>& O, const Vec3d& g) {
  int best = -1;
  for (int k = 0; k < 3; ++k)
    if (O.graspable[k] && (best < 0 || std::abs(g[k]) > std::abs(g[best]))) best = k;
  return best < 0 ? 0 : best;
}

AssemblyGrasp classify_grasp(const mobile::ObjectGeom<double>& O, const double* t) {
  const Mat3d R = to_matrix(Quatd{t[3], t[4], t[5], t[6]});
  AssemblyGrasp g;
  g.grasp_axis = closing_axis(O, R.col(1));
  const Vec3d z = R.col(2);
  int best = -1;
  for (int i = 0; i < 3; ++i)
    if (i != g.grasp_axis && (best < 0 || std::abs(z[i]) > std::abs(z[best]))) best = i;
  g.approach_axis = best;
  g.approach_sign = z[best] >= 0 ? 1 : -1;
  return g;
}

// Whether a grasp of object `obj` (0: object 1, 1: object 2) is listed (assembly_task.h).
// Closing along z is left out unless z is the object's only graspable axis (then nothing else
// could be listed; hand-made scenes only: the distribution's objects fit on y and z).
bool grasp_listed(const mobile::ObjectGeom<double>& O, int obj, const AssemblyGrasp& g) {
  if (!O.graspable[g.grasp_axis]) return false;
  if (g.grasp_axis == 2 && (O.graspable[0] || O.graspable[1])) return false;
  if (g.approach_axis == 2 && g.approach_sign > 0) return false;
  if (obj == 0 && g.approach_axis == 1 && g.approach_sign < 0) return false;
  if (obj == 1 && g.approach_axis == 0 && g.approach_sign > 0) return false;
  return true;
}

Posed base_frame(const double* r, const Posed& X_mount) { return Posed{rot_z(r[2]), {r[0], r[1], 0.0}} * X_mount; }

void put_pose(double* out, const Vec3d& p, const Quatd& q) {
  out[0] = p.x; out[1] = p.y; out[2] = p.z;
  out[3] = q.w; out[4] = q.x; out[5] = q.y; out[6] = q.z;
}

// X_W2 of object 2 on the T: spun by `spin` about object 1's +y face normal, its axis piercing
// the face at (ux, h1y, uz) in object 1's frame.
Posed stem_pose(const as::Params<double>& P, const Posed& X_W1, double spin, double ux, double uz) {
  const Mat3d R0{{{0, -1, 0}, {1, 0, 0}, {0, 0, 1}}};  // object 2's x -> object 1's +y
  const Mat3d R_12 = to_matrix(quat_axis_angle(Vec3d{0, 1, 0}, spin)) * R0;
  return X_W1 * Posed{R_12, {ux, P.object[0].half.y + P.object[1].half.x, uz}};
}

// A grasp X_OG inside mode g (assembly_task.h). side_b: where the TCP goes along the third axis
// when that is the object's x (+1 / -1: that half, scaled by U(0.3, 1); 0: anywhere, U(-1, 1)).
Posed sample_grasp(const mobile::ObjectGeom<double>& O, double finger_pad_half, const AssemblyGrasp& g, double side_b,
                   PhiloxStream& rng) {
  const int k = g.grasp_axis, a = g.approach_axis, b = 3 - k - a;
  const Vec3d y_G = unit(k, rng.uniform() < 0.5 ? -1.0 : 1.0);
  double tilt;
  if (a == 2) {
    tilt = rng.uniform(-30 * kDeg, 30 * kDeg);
  } else {  // an end or side approach: tilted so that the hand comes from above, at most 40
            // degrees (45 is the boundary with the top approach's mode: seeds stay in theirs)
    tilt = rng.uniform(20 * kDeg, 40 * kDeg);
    if ((to_matrix(quat_axis_angle(unit(k), tilt)) * unit(a, g.approach_sign)).z > 0) tilt = -tilt;
  }
  // clamped where the faces are too small for the turned pad (finger_pad_max_tilt); an end or side
  // approach then comes less from above
  const double max_tilt = mobile::finger_pad_max_tilt(std::min(O.half[a], O.half[b]), finger_pad_half);
  tilt = std::clamp(tilt, -max_tilt, max_tilt);
  const Vec3d z_G = to_matrix(quat_axis_angle(unit(k), tilt)) * unit(a, g.approach_sign);
  const Vec3d x_G = cross(y_G, z_G);
  const Mat3d R{{{x_G.x, y_G.x, z_G.x}, {x_G.y, y_G.y, z_G.y}, {x_G.z, y_G.z, z_G.z}}};
  // the whole finger pad on the faces (grasp_on_face): depth at least the pad's reach along a,
  // inside the side edges by its reach along b
  Vec3d p{0, 0, 0};
  const double ha = O.half[a];
  const double hb = std::max(0.0, O.half[b] - mobile::finger_pad_reach(R, b, finger_pad_half));
  const double depth = std::min(std::max(rng.uniform(0.008, 0.022), mobile::finger_pad_reach(R, a, finger_pad_half)), ha);
  p[a] = -g.approach_sign * (ha - depth);
  const double u = rng.uniform();
  p[b] = (b == 0 && side_b != 0) ? side_b * (0.3 + 0.7 * u) * hb : (2 * u - 1) * hb;
  return {R, p};
}

class AssemblyTask final : public TaskSpec {
 public:
  std::string name() const override { return "assembly"; }
  std::string summary() const override {
    return "two mobile Pandas pick one box each and hold them assembled into a T";
  }
  using TaskSpec::sample_scene;
  Scene draw_scene(std::uint64_t seed, Difficulty difficulty, int draw) const override {
    if (difficulty == Difficulty::kEasy) {
      DGCS_CHECK(draw == 0, "assembly: the easy preset has one draw per seed");
      return sample_assembly_scene(seed);
    }
    return draw_hard_assembly_scene(seed, draw);
  }
  std::unique_ptr<Problem> make_problem(const Scene& scene) const override {
    return std::make_unique<AssemblyProblem>(scene);
  }
  std::vector<double> reference_point(const Problem& problem) const override {
    return assembly_reference(as_assembly(problem));
  }
  int num_mode_codes() const override { return kAssemblyModeCodes; }
  std::string label_of_mode(int code) const override { return assembly_mode_of_code(code).label(); }
  std::vector<int> modes(const Problem& problem) const override {
    std::vector<int> codes;
    for (const AssemblyMode& m : assembly_modes(as_assembly(problem))) codes.push_back(assembly_mode_code(m));
    return codes;
  }
  std::vector<double> mode_seed(const Problem& problem, int code, PhiloxStream& rng) const override {
    return sample_assembly_seed(as_assembly(problem), assembly_mode_of_code(code), rng);
  }
  int classify_mode(const Problem& problem, const double* x) const override {
    return assembly_mode_code(classify_assembly_mode(as_assembly(problem), x));
  }
  void draw_solution(ScenePicture& picture, const Problem& problem, const double* x, Rgb color) const override;
  std::string solution_legend() const override { return "arms at the picks faint, assembling strong"; }
};

void AssemblyTask::draw_solution(ScenePicture& picture, const Problem& problem, const double* x, Rgb color) const {
  const AssemblyProblem& A = as_assembly(problem);
  const auto& P = A.params();
  struct Disc {
    Vec3d c;
    double r, alpha;
  };
  const Rgb base_color{150, 150, 150};
  std::vector<Disc> picks, holds;
  Vec3d tcps[4];
  for (int a = 0; a < 2; ++a) {
    const double* r = x + as::var_offset(a == 0 ? as::kRA : as::kRB);
    const double* t = x + as::var_offset(a == 0 ? as::kTA : as::kTB);
    const Mat3d R_t = to_matrix(Quatd{t[3], t[4], t[5], t[6]});
    const double opening = 2 * P.object[a].half[closing_axis(P.object[a], R_t.col(1))];
    picture.draw_sphere_top(Vec3d{r[0], r[1], 0.0}, P.base_radius, base_color, 0.3);
    const Vec3d heading{r[0] + P.base_radius * std::cos(r[2]), r[1] + P.base_radius * std::sin(r[2]), 0.0};
    picture.draw_segment_top(Vec3d{r[0], r[1], 0.0}, heading, {80, 80, 80}, 0.0);
    picture.draw_text_top(Vec3d{r[0], r[1], 0.0}, a == 0 ? "A" : "B", {0, 0, 0});
    for (int c = 0; c < 2; ++c) {
      const int v = c == 0 ? (a == 0 ? as::kQA1 : as::kQB1) : (a == 0 ? as::kQA2 : as::kQB2);
      panda::Kinematics<double> k;
      forward_kinematics(x + as::var_offset(v), r, P.arm[a].X_mount, k);
      for (int s = 0; s < panda::kNumSpheres; ++s) {
        const Vec3d cw = k.X_W[panda::kSpheres[s].frame] * panda::sphere_center_local(panda::kSpheres[s], opening);
        (c == 0 ? picks : holds).push_back({cw, panda::kSpheres[s].radius, c == 0 ? 0.25 : 0.5});
      }
      tcps[2 * a + c] = k.X_W[panda::kTcp].p;
    }
  }
  auto by_height = [](const Disc& a, const Disc& b) { return a.c.z < b.c.z; };
  std::sort(picks.begin(), picks.end(), by_height);
  std::sort(holds.begin(), holds.end(), by_height);
  for (const auto& d : picks) picture.draw_sphere_top(d.c, d.r, color, d.alpha);
  for (const auto& d : holds) picture.draw_sphere_top(d.c, d.r, color, d.alpha);
  // the assembled T over the arms (it is what the sample is about)
  const Rgb obj_color[2] = {{0, 130, 100}, {30, 200, 170}};  // not the initial objects' blue
  for (int o = 0; o < 2; ++o) {
    const double* p = x + as::var_offset(o == 0 ? as::kP1 : as::kP2);
    const Posed X = pose_from(Vec3d{p[0], p[1], p[2]}, normalized(Quatd{p[3], p[4], p[5], p[6]}));
    picture.draw_box_top(X, 2.0 * P.object[o].half, obj_color[o], 0.85);
  }
  for (const Vec3d& t : tcps) {
    picture.draw_segment_top(t - Vec3d{0.012, 0, 0}, t + Vec3d{0.012, 0, 0}, {0, 0, 0}, 0.0);
    picture.draw_segment_top(t - Vec3d{0, 0.012, 0}, t + Vec3d{0, 0.012, 0}, {0, 0, 0}, 0.0);
  }
}

}  // namespace

std::string AssemblyMode::label() const { return "a: " + grasp_label(a) + ", b: " + grasp_label(b); }

int assembly_mode_code(const AssemblyMode& m) { return 12 * grasp_code(m.a) + grasp_code(m.b); }

AssemblyMode assembly_mode_of_code(int code) {
  DGCS_CHECK(code >= 0 && code < kAssemblyModeCodes, "assembly: mode code " + std::to_string(code) + " out of range");
  return {grasp_of_code(code / 12), grasp_of_code(code % 12)};
}

std::vector<AssemblyMode> assembly_modes(const AssemblyProblem& problem) {
  const auto& P = problem.params();
  std::vector<AssemblyMode> modes;
  for (int ca = 0; ca < 12; ++ca) {
    const AssemblyGrasp ga = grasp_of_code(ca);
    if (!grasp_listed(P.object[0], 0, ga)) continue;
    for (int cb = 0; cb < 12; ++cb) {
      const AssemblyGrasp gb = grasp_of_code(cb);
      if (grasp_listed(P.object[1], 1, gb)) modes.push_back({ga, gb});
    }
  }
  return modes;
}

AssemblyMode classify_assembly_mode(const AssemblyProblem& problem, const double* x) {
  const auto& P = problem.params();
  return {classify_grasp(P.object[0], x + as::var_offset(as::kTA)), classify_grasp(P.object[1], x + as::var_offset(as::kTB))};
}

std::vector<double> sample_assembly_seed(const AssemblyProblem& problem, const AssemblyMode& mode, PhiloxStream& rng) {
  const auto& P = problem.params();
  for (int o = 0; o < 2; ++o) {
    const AssemblyGrasp& g = o == 0 ? mode.a : mode.b;
    DGCS_CHECK(g.grasp_axis >= 0 && g.grasp_axis < 3 && P.object[o].graspable[g.grasp_axis],
               "assembly mode: the object does not fit the gripper on that axis");
    DGCS_CHECK(g.approach_axis >= 0 && g.approach_axis < 3 && g.approach_axis != g.grasp_axis,
               "assembly mode: the approach axis must differ from the grasp axis");
  }
  std::vector<double> x(as::kNumX, 0.0);
  const Vec3d o1 = P.object_init[0].X_WB.p, o2 = P.object_init[1].X_WB.p;
  // p_1: above the midpoint of the objects, any yaw (measured from the direction that turns its
  // +y face towards object 2), a little roll
  const Vec3d mid = 0.5 * (o1 + o2);
  const double px = mid.x + rng.uniform(-0.12, 0.12), py = mid.y + rng.uniform(-0.12, 0.12);
  const double pz = P.table_top_z + rng.uniform(0.25, 0.45);
  const double phi = std::atan2(o2.y - o1.y, o2.x - o1.x);
  const double yaw = phi - kPi / 2 + rng.uniform(-kPi, kPi);
  const double roll = rng.uniform(-20 * kDeg, 20 * kDeg);
  const Quatd q1 = quat_from_yaw(yaw) * quat_axis_angle(Vec3d{1, 0, 0}, roll);
  const Posed X_W1 = pose_from(Vec3d{px, py, pz}, q1);
  // p_2: on the T
  const double spin = rng.uniform(-kPi, kPi);
  const double ux = rng.uniform(-0.9, 0.9) * P.contact_half_x, uz = rng.uniform(-0.9, 0.9) * P.contact_half_z;
  const Posed X_W2 = stem_pose(P, X_W1, spin, ux, uz);
  // r_a, r_b: outside the table's long side nearest the object, facing the midpoint of its
  // object's initial and assembled positions; then clamped into 90 % of the base box around the
  // nominal pose (the yaw first shifted by 2 pi next to the nominal yaw)
  const Vec3d tc = P.table.X_WB.p;
  const double box_xy = 0.9 * problem.options().base_box_xy, box_yaw = 0.9 * problem.options().base_box_yaw;
  double r[2][3];
  for (int a = 0; a < 2; ++a) {
    const Vec3d obj = a == 0 ? o1 : o2, held = a == 0 ? X_W1.p : X_W2.p;
    const double side = obj.x < tc.x ? -1.0 : (obj.x > tc.x ? 1.0 : (a == 0 ? -1.0 : 1.0));
    const Vec3d m = 0.5 * (obj + held);
    r[a][0] = tc.x + side * (P.table.half_size.x + P.base_radius + P.collision_margin + rng.uniform(0.01, 0.08));
    r[a][1] = m.y + rng.uniform(-0.2, 0.2);
    r[a][2] = std::atan2(m.y - r[a][1], m.x - r[a][0]) + rng.uniform(-0.3, 0.3);
    const double* nom = problem.nominal_base(a);
    for (int k = 0; k < 2; ++k) r[a][k] = std::clamp(r[a][k], nom[k] - box_xy, nom[k] + box_xy);
    r[a][2] = std::clamp(mobile::wrap_yaw_near(r[a][2], nom[2]), nom[2] - box_yaw, nom[2] + box_yaw);
  }
  // t_a, t_b: inside the mode, away from the T's contact
  const Posed X_1Ga = sample_grasp(P.object[0], P.finger_pad_half, mode.a, ux >= 0 ? -1.0 : 1.0, rng);
  const Posed X_2Gb = sample_grasp(P.object[1], P.finger_pad_half, mode.b, 1.0, rng);
  // q: IK of the four TCP poses
  const Posed X_W1i = P.object_init[0].X_WB, X_W2i = P.object_init[1].X_WB;
  const Posed targets[4] = {X_W1i * X_1Ga, X_W2i * X_2Gb, X_W1 * X_1Ga, X_W2 * X_2Gb};
  const int q_var[4] = {as::kQA1, as::kQB1, as::kQA2, as::kQB2};
  for (int c = 0; c < 4; ++c) {
    const int a = c % 2;
    scene_sampling::seed_ik(base_frame(r[a], P.arm[a].X_mount), targets[c], rng, x.data() + as::var_offset(q_var[c]));
  }
  put_pose(x.data() + as::var_offset(as::kP1), X_W1.p, q1);
  put_pose(x.data() + as::var_offset(as::kP2), X_W2.p, to_quat(X_W2.R));
  for (int a = 0; a < 2; ++a)
    for (int i = 0; i < 3; ++i) x[as::var_offset(a == 0 ? as::kRA : as::kRB) + i] = r[a][i];
  put_pose(x.data() + as::var_offset(as::kTA), X_1Ga.p, to_quat(X_1Ga.R));
  put_pose(x.data() + as::var_offset(as::kTB), X_2Gb.p, to_quat(X_2Gb.R));
  return x;
}

std::vector<double> assembly_reference(const AssemblyProblem& problem) {
  const auto& P = problem.params();
  const Scene& S = problem.scene();
  std::vector<double> x(as::kNumX, 0.0);
  double r[2][3];
  for (int a = 0; a < 2; ++a) {
    const PoseWxyz& b = S.robots[a].base;
    const Mat3d R = to_matrix(b.quat_wxyz);
    r[a][0] = b.position.x;
    r[a][1] = b.position.y;
    r[a][2] = std::atan2(R.m[1][0], R.m[0][0]);
  }
  const Vec3d tc = P.table.X_WB.p;
  const double phi = std::atan2(r[1][1] - r[0][1], r[1][0] - r[0][0]);
  const Quatd q1 = quat_from_yaw(phi - kPi / 2);
  const Posed X_W1 = pose_from(Vec3d{tc.x, tc.y, P.table_top_z + 0.3}, q1);
  const Posed X_W2 = stem_pose(P, X_W1, 0.0, 0.0, 0.0);
  put_pose(x.data() + as::var_offset(as::kP1), X_W1.p, q1);
  put_pose(x.data() + as::var_offset(as::kP2), X_W2.p, to_quat(X_W2.R));
  for (int a = 0; a < 2; ++a)
    for (int i = 0; i < 3; ++i) x[as::var_offset(a == 0 ? as::kRA : as::kRB) + i] = r[a][i];
  // top grasps: TCP z down the object's z, fingers along y (else x, else z), 15 mm below the top,
  // along x at 60 % towards the object's end away from the contact (+x for both)
  for (int o = 0; o < 2; ++o) {
    const auto& O = P.object[o];
    const int k = O.graspable[1] ? 1 : (O.graspable[0] ? 0 : 2);
    const int a = k == 2 ? 0 : 2;
    const Vec3d y_G = unit(k), z_G = unit(a, -1), x_G = cross(y_G, z_G);
    const Mat3d R{{{x_G.x, y_G.x, z_G.x}, {x_G.y, y_G.y, z_G.y}, {x_G.z, y_G.z, z_G.z}}};
    Vec3d p{0, 0, 0};
    p[a] = O.half[a] - std::min(0.015, O.half[a]);
    if (k != 0 && a != 0) p.x = 0.6 * std::max(0.0, O.half.x - P.finger_pad_half);
    put_pose(x.data() + as::var_offset(o == 0 ? as::kTA : as::kTB), p, to_quat(R));
  }
  for (int v : {as::kQA1, as::kQB1, as::kQA2, as::kQB2})
    for (int i = 0; i < 7; ++i) x[as::var_offset(v) + i] = panda::kReady[i];
  return x;
}

const TaskSpec& assembly_task() {
  static const AssemblyTask task;
  return task;
}

}  // namespace dgcs
