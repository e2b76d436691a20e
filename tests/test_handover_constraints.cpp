// The Handover constraints (handover_eval.h, HandoverProblem): the layout (variables, bounds,
// sampling order, which variables each block touches), every block's Jacobian against central
// differences at random points and at a feasible solution, float against double, a feasible
// solution made by projecting a mode seed, and perturbations of it that break the expected block.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/math/philox.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/projection/projector.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/handover_task.h"
#include "jacobian_check.h"

using namespace dgcs;
namespace ho = dgcs::handover;

namespace {

// Jacobians against central differences: tests/jacobian_check.h (kinks only where the two
// one-sided differences disagree and the analytic value matches one of them).
using test::check_fd;
using Fd = test::FdResult;

// The index of Jacobian entry (row, col) in P's structure (-1: not in it).
int entry_of(const Problem& P, int row, int col) {
  std::vector<int> rows(P.jacobian_nnz()), cols(P.jacobian_nnz());
  P.jacobian_structure(rows.data(), cols.data());
  for (int e = 0; e < P.jacobian_nnz(); ++e)
    if (rows[e] == row && cols[e] == col) return e;
  return -1;
}

Quatd random_quat(PhiloxStream& rng) { return normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()}); }

// A random point: the object poses around the handover region and the goal, bases near their
// nominal poses, grasps near the object, joints uniform, quaternions slightly off unit.
std::vector<double> random_x(PhiloxStream& rng, const HandoverProblem& P) {
  std::vector<double> x(ho::kNumX);
  auto pose = [&](int v, Vec3d c, double spread) {
    double* o = x.data() + ho::var_offset(v);
    for (int i = 0; i < 3; ++i) o[i] = c[i] + rng.uniform(-spread, spread);
    const Quatd q = random_quat(rng);
    const double s = rng.uniform(0.95, 1.05);
    o[3] = s * q.w; o[4] = s * q.x; o[5] = s * q.y; o[6] = s * q.z;
  };
  pose(ho::kPh, {0, 0, 0.3}, 0.3);
  pose(ho::kP, P.params().X_WG.p + Vec3d{0, 0, 0.05}, 0.1);
  pose(ho::kTa, {0, 0, 0}, 0.05);
  pose(ho::kTb, {0, 0, 0}, 0.05);
  for (int a = 0; a < 2; ++a) {
    double* r = x.data() + ho::var_offset(a == 0 ? ho::kRa : ho::kRb);
    for (int i = 0; i < 3; ++i) r[i] = P.nominal_base(a)[i] + rng.uniform(-0.3, 0.3);
  }
  for (int v : {ho::kQa1, ho::kQa2, ho::kQb2, ho::kQb3})
    for (int i = 0; i < 7; ++i) x[ho::var_offset(v) + i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
  return x;
}

// One feasible solution of scene `seed`: the first of a few mode seeds that projects (Ipopt
// without a time budget: deterministic).
std::vector<double> feasible_solution(const HandoverProblem& P, int* tried = nullptr) {
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  Projector proj(opt);
  const auto modes = handover_modes(P);
  for (int i = 0; i < 12; ++i) {
    PhiloxStream rng(5, std::uint64_t(i));
    const auto r = proj.project(P, sample_handover_seed(P, modes[size_t(i) % modes.size()], rng));
    if (tried) *tried = i + 1;
    if (r.feasible) return r.x;
  }
  return {};
}

std::set<std::string> violated(const Problem& P, const std::vector<double>& x) {
  std::set<std::string> fams;
  const auto rep = check_violation(P, x.data());
  for (const auto& b : rep.blocks)
    if (b.max_violation > 1e-6) fams.insert(b.family);
  if (rep.max_bound > 1e-6) fams.insert("bounds");
  return fams;
}

}  // namespace

TEST(HandoverConstraints, LayoutNamesVariablesBoundsAndSamplingOrder) {
  const Scene scene = sample_handover_scene(3);
  const HandoverProblem P(scene);
  EXPECT_EQ(P.task(), "handover");
  EXPECT_EQ(P.num_variables(), 62);
  const std::vector<std::string> names = {"p_h", "p", "r_a", "r_b", "t_a", "t_b", "q_a1", "q_a2", "q_b2", "q_b3"};
  ASSERT_EQ(P.variables().size(), names.size());
  for (size_t v = 0; v < names.size(); ++v) {
    EXPECT_EQ(P.variables()[v].name, names[v]);
    EXPECT_EQ(P.variables()[v].offset, ho::var_offset(int(v)));
  }
  EXPECT_EQ(P.variable("r_b").kind, "base_se2");
  EXPECT_EQ(P.variable("r_b").size, 3);
  EXPECT_EQ(P.variable("t_b").kind, "pose_wxyz");
  EXPECT_EQ(P.variable("q_b3").kind, "joints");
  EXPECT_EQ(P.variable("q_b3").offset, 55);
  // bounds: bases in their boxes around the nominal poses, joint limits, quaternion components
  const int ra = P.variable("r_a").offset, rb = P.variable("r_b").offset;
  EXPECT_DOUBLE_EQ(P.lower()[ra], scene.robots[0].base.position.x - 0.30);
  EXPECT_DOUBLE_EQ(P.upper()[ra + 1], scene.robots[0].base.position.y + 0.30);
  EXPECT_NEAR(P.upper()[ra + 2], 0 + panda::kPi / 6, 1e-15);  // A faces +x: yaw 0
  EXPECT_DOUBLE_EQ(P.lower()[rb], scene.robots[1].base.position.x - 0.30);
  EXPECT_NEAR(P.lower()[rb + 2], panda::kPi - panda::kPi / 6, 1e-12);  // B faces -x: yaw pi
  EXPECT_NEAR(P.upper()[rb + 2], panda::kPi + panda::kPi / 6, 1e-12);
  EXPECT_EQ(P.nominal_base(1)[0], scene.robots[1].base.position.x);
  EXPECT_EQ(P.lower()[P.variable("q_a2").offset + 3], panda::kJointLower[3]);
  EXPECT_EQ(P.upper()[P.variable("p_h").offset + 3], 1.0);
  // the sampling order p -> r -> t -> q
  const std::vector<std::pair<std::string, std::vector<std::string>>> order = {
      {"p_h", {}}, {"p", {}}, {"r_a", {"p_h"}}, {"r_b", {"p_h", "p", "r_a"}}, {"t_a", {"p_h", "r_a"}},
      {"t_b", {"p_h", "r_b", "t_a"}}, {"q_a1", {"r_a", "t_a"}}, {"q_a2", {"r_a", "t_a", "p_h"}},
      {"q_b2", {"r_b", "t_b", "p_h", "q_a2", "r_a"}}, {"q_b3", {"r_b", "t_b", "p"}}};
  ASSERT_EQ(P.sampling_order().size(), order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    EXPECT_EQ(P.sampling_order()[i].variable, order[i].first);
    EXPECT_EQ(P.sampling_order()[i].parents, order[i].second);
  }
  // every family, and the variables each block touches
  std::map<std::string, std::vector<int>> vars;
  std::map<std::string, int> count;
  for (const auto& b : P.blocks()) {
    vars[b.name] = b.vars;
    ++count[b.family];
  }
  EXPECT_EQ(count.size(), size_t(ho::kNumBlockKinds));
  const int n_obs = int(scene.obstacles.size());
  EXPECT_EQ(count["quat_norm"], 4);
  EXPECT_EQ(count["collision_pick"], n_obs + 1);
  EXPECT_EQ(count["collision_place"], n_obs + 1);
  EXPECT_EQ(count["object_handover_clear"], n_obs + 1);
  EXPECT_EQ(count["object_place_clear"], n_obs);
  EXPECT_EQ(count["collision_arms"], 1);
  EXPECT_EQ(vars["pick_position"], (std::vector<int>{ho::kRa, ho::kTa, ho::kQa1}));
  EXPECT_EQ(vars["handover_orientation[b]"], (std::vector<int>{ho::kPh, ho::kRb, ho::kTb, ho::kQb2}));
  EXPECT_EQ(vars["place_position"], (std::vector<int>{ho::kP, ho::kRb, ho::kTb, ho::kQb3}));
  EXPECT_EQ(vars["collision_arms"], (std::vector<int>{ho::kRa, ho::kRb, ho::kQa2, ho::kQb2}));
  EXPECT_EQ(vars["collision_handover_object[a]"], (std::vector<int>{ho::kPh, ho::kRa, ho::kQa2}));
  EXPECT_EQ(vars["collision_handover_b[table]"], (std::vector<int>{ho::kRb, ho::kQb2}));
  EXPECT_EQ(vars["collision_pick_object[object]"], (std::vector<int>{ho::kRa, ho::kQa1}));
  EXPECT_EQ(vars["base_base"], (std::vector<int>{ho::kRa, ho::kRb}));
  EXPECT_EQ(count["arm_above_base_plane"], 4);  // one per arm configuration
  EXPECT_EQ(vars["arm_above_base_plane[pick]"], (std::vector<int>{ho::kRa, ho::kQa1}));
  EXPECT_EQ(vars["arm_above_base_plane[handover_a]"], (std::vector<int>{ho::kRa, ho::kQa2}));
  EXPECT_EQ(vars["arm_above_base_plane[handover_b]"], (std::vector<int>{ho::kRb, ho::kQb2}));
  EXPECT_EQ(vars["arm_above_base_plane[place]"], (std::vector<int>{ho::kRb, ho::kQb3}));
  for (const auto& b : P.blocks())
    if (b.family == "arm_above_base_plane") {
      EXPECT_EQ(b.type, ConstraintType::kInequality);
      EXPECT_EQ(b.rows, 1);
    }
  EXPECT_EQ(vars["grasp_palm_clear[b]"], (std::vector<int>{ho::kTb}));
  EXPECT_EQ(vars["quat_norm[t_a]"], (std::vector<int>{ho::kTa}));
  EXPECT_EQ(vars["object_place_clear[" + scene.obstacles[0].name + "]"], (std::vector<int>{ho::kP}));
  // the Jacobian is sparse
  EXPECT_LT(P.jacobian_nnz(), P.num_constraints() * P.num_variables() / 4);
}

// The problem refuses the scene, and the message names every one of `words` (the field).
static void expect_refused(const Scene& s, std::initializer_list<const char*> words, const char* what) {
  try {
    HandoverProblem P(s);
    ADD_FAILURE() << what << ": accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    for (const char* w : words) EXPECT_NE(m.find(w), std::string::npos) << what << ": '" << m << "' lacks '" << w << "'";
  }
}

TEST(HandoverConstraints, RefusesScenesItCannotModel) {
  const Scene scene = sample_handover_scene(3);
  EXPECT_NO_THROW(HandoverProblem{scene});
  Scene s = scene;
  s.robots[1].mobile = false;
  expect_refused(s, {"must be mobile"}, "fixed robot");
  s = scene;
  s.objects[0].size = {0.09, 0.09, 0.09};
  s.objects[0].pose.position.z = 0.045;
  expect_refused(s, {"fits the gripper on no axis"}, "too big");
  s = scene;
  s.objects[0].size = {0.09, 0.08, 0.05};  // fits on z alone: no admitted mode can be feasible
  s.objects[0].pose.position.z = 0.025;
  expect_refused(s, {"scene.objects[0].size", "only along its z axis"}, "z only");
  s = scene;
  s.task = "pick-place";
  expect_refused(s, {"not handover"}, "task");
  s = scene;
  s.table.pose.position.y = -0.05;
  expect_refused(s, {"scene.table.pose.position", "origin"}, "table moved");
  s = scene;
  s.table.pose.quat_wxyz = quat_from_yaw(-0.1);
  expect_refused(s, {"scene.table.pose.quat_wxyz"}, "table rotated");
  s = scene;
  s.objects[0].pose.quat_wxyz = s.objects[0].pose.quat_wxyz * quat_axis_angle(Vec3d{0, 1, 0}, 0.2);
  expect_refused(s, {"scene.objects[0]", ".pose.quat_wxyz", "upright"}, "object tilted");
  s = scene;
  s.objects[0].pose.position.z -= 0.01;
  expect_refused(s, {"scene.objects[0]", ".pose.position.z", "rests on the table top"}, "object sunk");
  s = scene;
  s.robots[1].base.position.z = -0.2;
  expect_refused(s, {"scene.robots[1]", ".base.position.z", "table top's height"}, "base lowered");
}

TEST(HandoverConstraints, ZClosingIsNotGraspableWhenAnotherAxisFits) {
  // handover_modes admit closing along z only for an object that fits on no other axis (now
  // refused); the problem's graspable set agrees, in double and float
  Scene s = sample_handover_scene(3);
  s.objects[0].size = {0.05, 0.06, 0.07};  // fits on x, y and z
  s.objects[0].pose.position.z = 0.035;
  const HandoverProblem P(s);
  EXPECT_TRUE(P.params().object.graspable[0]);
  EXPECT_TRUE(P.params().object.graspable[1]);
  EXPECT_FALSE(P.params().object.graspable[2]);
  EXPECT_FALSE(P.params_float().object.graspable[2]);
  for (const HandoverMode& m : handover_modes(P)) {
    EXPECT_NE(m.a.grasp_axis, 2);
    EXPECT_NE(m.b.grasp_axis, 2);
  }
  // the closing direction 50 degrees from y towards z: still the y grasp
  const Quatd q = quat_axis_angle(Vec3d{1, 0, 0}, 50 * panda::kPi / 180);
  const double t[7] = {0, 0, 0, q.w, q.x, q.y, q.z};
  EXPECT_EQ(mobile::grasp_axis(P.params().object, t), 1);
}

TEST(HandoverConstraints, JacobianMatchesCentralDifferencesAtRandomPoints) {
  int entries = 0, kinks = 0;
  for (std::uint64_t seed : {1, 2}) {
    const HandoverProblem P(sample_handover_scene(seed));
    PhiloxStream rng(31 + seed, 0);
    for (int trial = 0; trial < 15; ++trial) {
      const Fd r = check_fd(P, random_x(rng, P));
      EXPECT_LE(r.worst, 1e-5) << r.where;
      entries += r.entries;
      kinks += r.kinks;
    }
  }
  EXPECT_LT(kinks, entries / 100) << kinks << " of " << entries << " entries at a kink";
}

// Float against double: the same code in float rounds at ~6e-8 relative; through the mobile
// FK (a base and 7 joints: ~10 chained rotations, lever arms up to ~1 m) that grows to a few
// 1e-7 relative in values and Jacobian entries (measured: at most 2.3e-7 in values, 2.1e-6 in
// Jacobian entries over these points). The tolerances below (1e-5 values, 2e-5 Jacobian
// entries, relative to 1 + |double|) leave ~10x headroom over that and allow no exceptions: an
// entry can only be off by more where float and double take different branches (nearest
// sphere or pair, face region, grasp axis), which needs two candidates within float rounding
// (~1e-6 m) of each other: a ~1e-4 chance per row at a random point, met by none of these
// points; the old budget (about 1 % of entries) would have hidden a real float-only error.
TEST(HandoverConstraints, FloatAgreesWithDouble) {
  const HandoverProblem P(sample_handover_scene(4));
  PhiloxStream rng(41, 0);
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  for (int trial = 0; trial < 10; ++trial) {
    const auto x = random_x(rng, P);
    std::vector<float> xf(x.begin(), x.end());
    std::vector<double> f(m), J(nnz);
    std::vector<float> ff(m), Jf(nnz);
    P.evaluate(x.data(), f.data(), J.data());
    P.evaluate(xf.data(), ff.data(), Jf.data());
    // the tolerances: see the comment above the test
    for (int i = 0; i < m; ++i) EXPECT_NEAR(ff[i], f[i], 1e-5 * (1 + std::abs(f[i]))) << "row " << i;
    int off = 0;
    for (int e = 0; e < nnz; ++e) off += !(std::abs(Jf[e] - J[e]) <= 2e-5 * (1 + std::abs(J[e])));
    EXPECT_EQ(off, 0) << off << " Jacobian entries differ";
  }
}

TEST(HandoverConstraints, ProjectedModeSeedIsFeasibleAndPerturbationsBreakTheRightBlock) {
  const Scene scene = sample_handover_scene(2);
  const HandoverProblem P(scene);
  const auto x = feasible_solution(P);
  ASSERT_FALSE(x.empty()) << "no mode seed of scene 2 projected";
  const auto rep = check_violation(P, x.data());
  EXPECT_LE(rep.max_violation(), kFeasibilityTolerance);
  // the Jacobian at the solution (collision rows near contact)
  const Fd r = check_fd(P, x);
  EXPECT_LE(r.worst, 1e-5) << r.where;
  {
    // a smooth entry planted 5e-5 off (pick_position's x row, A's joint 2) is caught
    int row = -1;
    for (const auto& b : P.blocks())
      if (b.name == "pick_position") row = b.row;
    const int e = entry_of(P, row, P.variable("q_a1").offset + 1);
    ASSERT_GE(e, 0);
    const Fd planted = check_fd(P, x, [e](std::vector<double>& J) { J[e] += 5e-5; });
    EXPECT_GT(planted.worst, 4e-5);
    EXPECT_EQ(planted.where, "pick_position / column " + std::to_string(P.variable("q_a1").offset + 1));
  }

  auto at = [&](const char* var) { return P.variable(var).offset; };
  auto v = x;
  v[at("q_a1") + 3] += 0.05;  // bend A's elbow at the pick
  EXPECT_TRUE(violated(P, v).count("pick_position"));
  v = x;
  v[at("q_b2") + 6] += 0.3;  // turn B's wrist at the handover
  EXPECT_TRUE(violated(P, v).count("handover_orientation"));
  v = x;
  v[at("r_a") + 2] += 0.05;  // turn A's base: the TCP moves at pick and handover
  EXPECT_TRUE(violated(P, v).count("pick_position"));
  EXPECT_TRUE(violated(P, v).count("handover_position"));
  v = x;
  v[at("r_b")] = 0.3;  // B's base under the table
  EXPECT_TRUE(violated(P, v).count("base_table"));
  v = x;
  v[at("r_b")] = v[at("r_a")] + 0.1;  // the bases on top of each other
  v[at("r_b") + 1] = v[at("r_a") + 1];
  EXPECT_TRUE(violated(P, v).count("base_base"));
  v = x;
  v[at("p")] += 0.4;  // the placement out of the goal region
  EXPECT_TRUE(violated(P, v).count("place_in_goal"));
  v = x;
  v[at("p_h") + 2] = 0.0;  // the object at the handover sunk into the table
  EXPECT_TRUE(violated(P, v).count("object_handover_clear"));
  v = x;
  v[at("t_b") + 3] *= 1.01;  // not a unit quaternion
  EXPECT_TRUE(violated(P, v).count("quat_norm"));
  v = x;
  for (int i = 0; i < 3; ++i) v[at("r_b") + i] = x[at("r_a") + i];  // B where A is, in A's pose
  for (int i = 0; i < 7; ++i) v[at("q_b2") + i] = x[at("q_a2") + i];
  EXPECT_TRUE(violated(P, v).count("collision_arms"));
  // B at the place folded down in front of its base (shoulder forward at its limit, elbow
  // down): its wrist and forearm below the table top's plane, what the first version's
  // feasible solutions showed (spheres 13.8 cm below z = 0 inside the own base disc)
  v = x;
  {
    const double q_down[7] = {0, panda::kJointUpper[1], 0, -1.6, 0, 1.0, 0};
    std::copy(q_down, q_down + 7, v.begin() + at("q_b3"));
    panda::Kinematics<double> k;
    mobile::mobile_fk(P.params().arm[1], &v[at("r_b")], &v[at("q_b3")], k);
    double lowest = 1e30;
    for (int s = 0; s < panda::kNumSpheres; ++s)
      if (panda::kSpheres[s].body >= 2 && panda::kSpheres[s].body <= 7)
        lowest = std::min(lowest, mobile::arm_sphere_world(P.params().arm[1], k, s, 0.04).z - panda::kSpheres[s].radius);
    EXPECT_LT(lowest, P.params().table_top_z - 0.05);
  }
  EXPECT_TRUE(violated(P, v).count("arm_above_base_plane"));
  {
    const auto rep_v = check_violation(P, v.data());
    for (const auto& b : rep_v.blocks)
      if (b.family == "arm_above_base_plane") {
        if (b.name == "arm_above_base_plane[place]") {
          EXPECT_GT(b.max_violation, 0.05) << b.name;
        } else {
          EXPECT_LE(b.max_violation, 1e-6) << b.name;
        }
      }
  }
  v = x;
  v[at("q_a1") + 1] = 2.0;  // beyond joint 2's limit
  EXPECT_TRUE(violated(P, v).count("bounds"));
  // an obstacle where the object is handed over, one where it is placed
  Scene s2 = scene;
  s2.obstacles[0].pose.position = {x[at("p_h")], x[at("p_h") + 1], x[at("p_h") + 2]};
  s2.obstacles[1].pose.position = {x[at("p")] + 0.01, x[at("p") + 1], 0.05};
  const HandoverProblem P2(s2);
  const auto fams = violated(P2, x);
  EXPECT_TRUE(fams.count("object_handover_clear"));
  EXPECT_TRUE(fams.count("object_place_clear"));
  EXPECT_TRUE(fams.count("collision_place_object") || fams.count("collision_place"));
}

TEST(HandoverConstraints, FloatGeometryIsTheDoubleOneAtTheGraspableBoundary) {
  // a side of exactly kMaxOpening - opening_clearance = 0.075 m: graspable in double; the float
  // geometry used to be built from float-rounded sides (0.075000003 > 0.075: not graspable)
  Scene s = sample_handover_scene(3);
  s.objects[0].size = {0.075, 0.06, 0.10};
  s.objects[0].pose.position.z = 0.05;
  const HandoverProblem P(s);
  const auto& O = P.params().object;
  const auto& F = P.params_float().object;
  ASSERT_TRUE(O.graspable[0]);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(F.graspable[k], O.graspable[k]) << "axis " << k;
    EXPECT_EQ(F.half[k], float(O.half[k]));
  }
  ASSERT_EQ(F.n_spheres, O.n_spheres);
  EXPECT_EQ(F.sphere_r, float(O.sphere_r));
  // so float and double agree on the rows of A's top grasp closing along x (the float rows took
  // y, the only axis they thought graspable, for the grasp axis and disagreed by O(1))
  auto ref = handover_reference(P);
  const Mat3d R_OG{{{0, 1, 0}, {1, 0, 0}, {0, 0, -1}}};  // x_G = e_y, y_G = e_x (closing), z_G = -e_z
  const Quatd qt = to_quat(R_OG);
  const double ta[7] = {0, 0, O.half.z - 0.015, qt.w, qt.x, qt.y, qt.z};
  std::copy(ta, ta + 7, ref.begin() + ho::var_offset(ho::kTa));
  EXPECT_EQ(mobile::grasp_axis(O, ta), 0);
  std::vector<float> xf(ref.begin(), ref.end());
  const int m = P.num_constraints();
  std::vector<double> f(m);
  std::vector<float> ff(m);
  P.evaluate(ref.data(), f.data(), nullptr);
  P.evaluate(xf.data(), ff.data(), nullptr);
  for (const auto& b : P.blocks())
    for (int r = b.row; r < b.row + b.rows; ++r) EXPECT_NEAR(ff[r], f[r], 2e-5 * (1 + std::abs(f[r]))) << b.name;
}

// The base box: options change the bounds, nonsense options are refused naming the option, and
// a seed whose yaw is B's heading written as -pi + e (outside [5 pi / 6, 7 pi / 6]) is shifted by
// 2 pi into the bounds before the projection (wrap_seed_yaws); one inside is left alone.
TEST(HandoverConstraints, BaseBoxBoundsOptionsAndYawWrap) {
  const Scene scene = sample_handover_scene(3);
  HandoverOptions o;
  o.base_box_xy = 0.1;
  o.base_box_yaw = 0.2;
  const HandoverProblem P(scene, o);
  const int rb = P.variable("r_b").offset;
  EXPECT_DOUBLE_EQ(P.upper()[rb], scene.robots[1].base.position.x + 0.1);
  EXPECT_DOUBLE_EQ(P.lower()[rb + 1], scene.robots[1].base.position.y - 0.1);
  EXPECT_NEAR(P.upper()[rb + 2] - P.lower()[rb + 2], 0.4, 1e-12);
  for (double bad : {0.0, -0.1, std::nan("")}) {
    HandoverOptions b;
    b.base_box_xy = bad;
    try {
      HandoverProblem{scene, b};
      ADD_FAILURE() << "base_box_xy " << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("base_box_xy"), std::string::npos) << e.what();
    }
  }
  for (double bad : {0.0, 4.0}) {
    HandoverOptions b;
    b.base_box_yaw = bad;
    try {
      HandoverProblem{scene, b};
      ADD_FAILURE() << "base_box_yaw " << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("base_box_yaw"), std::string::npos) << e.what();
    }
  }
  const HandoverProblem D(scene);
  std::vector<double> x(size_t(D.num_variables()), 0.0);
  const int ra = D.variable("r_a").offset, rbd = D.variable("r_b").offset;
  x[size_t(ra + 2)] = 2 * panda::kPi + 0.1;  // A's yaw 0.1, written one turn up
  x[size_t(rbd + 2)] = -panda::kPi + 0.1;    // B's yaw pi + 0.1
  x[0] = 123.0;                              // not a yaw: untouched even out of bounds
  const auto w = wrap_seed_yaws(D, x);
  EXPECT_NEAR(w[size_t(ra + 2)], 0.1, 1e-12);
  EXPECT_NEAR(w[size_t(rbd + 2)], panda::kPi + 0.1, 1e-12);
  EXPECT_GE(w[size_t(rbd + 2)], D.lower()[size_t(rbd + 2)]);
  EXPECT_EQ(w[0], 123.0);
  x[size_t(rbd + 2)] = panda::kPi - 0.2;  // inside: unchanged
  EXPECT_EQ(wrap_seed_yaws(D, x)[size_t(rbd + 2)], panda::kPi - 0.2);
  EXPECT_THROW(wrap_seed_yaws(D, std::vector<double>(3, 0.0)), Error);
}
