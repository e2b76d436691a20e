// The Assembly constraints (core/include/dgcs/problem/assembly_eval.h, AssemblyProblem): the
// layout (variables, blocks and what they touch, the sampling order), every block's Jacobian
// against central differences at random points and around a feasible solution, float against
// double, a feasible solution (a mode seed projected by Ipopt) and perturbations of it that
// break the expected blocks, and the scenes the problem refuses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>
#include <map>
#include <set>

#include "dgcs/error.h"
#include "dgcs/io/variables_json.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/projection/projector.h"
#include "dgcs/scenes/assembly_sampler.h"
#include "dgcs/scenes/assembly_task.h"
#include "jacobian_check.h"

using namespace dgcs;
namespace as = dgcs::assembly;

namespace {

// Jacobians against central differences: tests/jacobian_check.h (kinks only where the two
// one-sided differences disagree and the analytic value matches one of them).
using test::check_fd;

// The index of Jacobian entry (row, col) in P's structure (-1: not in it).
int entry_of(const Problem& P, int row, int col) {
  std::vector<int> rows(P.jacobian_nnz()), cols(P.jacobian_nnz());
  P.jacobian_structure(rows.data(), cols.data());
  for (int e = 0; e < P.jacobian_nnz(); ++e)
    if (rows[e] == row && cols[e] == col) return e;
  return -1;
}

Quatd random_quat(PhiloxStream& rng) { return normalized(Quatd{rng.normal(), rng.normal(), rng.normal(), rng.normal()}); }

// A random point: poses above the table, bases around it, grasps near the objects, joints within
// their limits; quaternions slightly off unit.
std::vector<double> random_x(PhiloxStream& rng) {
  std::vector<double> x(as::kNumX);
  auto pose = [&](double* p, double spread_xy, double z0, double z1) {
    p[0] = rng.uniform(-spread_xy, spread_xy);
    p[1] = rng.uniform(-spread_xy, spread_xy);
    p[2] = rng.uniform(z0, z1);
    const Quatd q = random_quat(rng);
    const double s = rng.uniform(0.9, 1.1);
    p[3] = s * q.w; p[4] = s * q.x; p[5] = s * q.y; p[6] = s * q.z;
  };
  pose(&x[as::var_offset(as::kP1)], 0.3, 0.0, 0.5);
  pose(&x[as::var_offset(as::kP2)], 0.3, 0.0, 0.5);
  for (int v : {as::kRA, as::kRB}) {
    double* r = &x[as::var_offset(v)];
    r[0] = (v == as::kRA ? -1 : 1) * rng.uniform(0.5, 0.8);
    r[1] = rng.uniform(-0.6, 0.6);
    r[2] = rng.uniform(-3.5, 3.5);
  }
  pose(&x[as::var_offset(as::kTA)], 0.06, -0.06, 0.06);
  pose(&x[as::var_offset(as::kTB)], 0.06, -0.06, 0.06);
  for (int v : {as::kQA1, as::kQB1, as::kQA2, as::kQB2})
    for (int i = 0; i < 7; ++i) x[as::var_offset(v) + i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
  return x;
}

constexpr std::uint64_t kSceneSeed = 7;

// A feasible solution of scene kSceneSeed: the first of the task's mode seeds (modes in order,
// PhiloxStream(1000 + i, 0)) that the projection (no time budget: deterministic) makes feasible.
const std::vector<double>& feasible_solution(const AssemblyProblem& P) {
  static std::vector<double> x;
  if (!x.empty()) return x;
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  const auto modes = assembly_modes(P);
  for (int i = 0; i < 40 && x.empty(); ++i) {
    PhiloxStream rng(1000 + i, 0);
    const auto seed = sample_assembly_seed(P, modes[i % modes.size()], rng);
    const auto r = project(P, seed, opt);
    if (r.feasible) x = r.x;
  }
  return x;
}

std::set<std::string> violated_families(const Problem& P, const std::vector<double>& x) {
  std::set<std::string> fams;
  for (const auto& b : check_violation(P, x.data()).blocks)
    if (b.max_violation > 1e-6) fams.insert(b.family);
  return fams;
}

}  // namespace

TEST(AssemblyConstraints, LayoutNamesVariablesAndSparsity) {
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  EXPECT_EQ(P.task(), "assembly");
  EXPECT_EQ(P.num_variables(), 62);
  ASSERT_EQ(P.variables().size(), 10u);
  const char* names[10] = {"p_1", "p_2", "r_a", "r_b", "t_a", "t_b", "q_a1", "q_b1", "q_a2", "q_b2"};
  for (int v = 0; v < 10; ++v) {
    EXPECT_EQ(P.variables()[v].name, names[v]);
    EXPECT_EQ(P.variables()[v].offset, as::var_offset(v));
    EXPECT_EQ(P.variables()[v].size, as::var_size(v));
  }
  EXPECT_EQ(P.variable("r_b").kind, "base_se2");
  EXPECT_EQ(P.variable("t_a").kind, "pose_wxyz");
  EXPECT_EQ(P.variable("q_b2").kind, "joints");
  EXPECT_THROW(P.variable("q"), Error);
  const int n_obs = int(P.scene().obstacles.size());
  std::map<std::string, int> count;
  for (const auto& b : P.blocks()) {
    ++count[b.family];
    auto vars = [&](std::vector<int> v) { EXPECT_EQ(b.vars, v) << b.name; };
    if (b.family.rfind("assembly_", 0) == 0 && b.family != "assembly_height") vars({as::kP1, as::kP2});
    if (b.family == "assembly_height") vars({as::kP1});
    if (b.name == "pick_position[a]") vars({as::kRA, as::kTA, as::kQA1});
    if (b.name == "hold_orientation[b]") vars({as::kP2, as::kRB, as::kTB, as::kQB2});
    if (b.name == "grasp_axis[b]") vars({as::kTB});
    if (b.name == "collision_pick[b,table]") vars({as::kRB, as::kQB1});
    if (b.name == "collision_assembly[a,object_2]") vars({as::kP2, as::kRA, as::kQA2});
    if (b.name == "collision_assembly[b,object_2]") vars({as::kP2, as::kRB, as::kQB2});
    if (b.family == "collision_arms") vars({as::kRA, as::kRB, as::kQA2, as::kQB2});
    if (b.name == "object_clear[object_2,table]") vars({as::kP2});
    if (b.family == "base_base") vars({as::kRA, as::kRB});
    if (b.name == "arm_above_base_plane[a,pick]") vars({as::kRA, as::kQA1});
    if (b.name == "arm_above_base_plane[b,pick]") vars({as::kRB, as::kQB1});
    if (b.name == "arm_above_base_plane[a,assembly]") vars({as::kRA, as::kQA2});
    if (b.name == "arm_above_base_plane[b,assembly]") vars({as::kRB, as::kQB2});
    if (b.family == "arm_above_base_plane") {
      EXPECT_EQ(b.type, ConstraintType::kInequality);
    }
  }
  EXPECT_EQ(count.size(), size_t(as::kNumBlockKinds));
  EXPECT_EQ(count["quat_norm"], 4);
  EXPECT_EQ(count["collision_pick"], 2 * (n_obs + 3));      // table, obstacles, both objects
  EXPECT_EQ(count["collision_assembly"], 2 * (n_obs + 3));
  EXPECT_EQ(count["object_clear"], 2 * (n_obs + 1));
  EXPECT_EQ(count["collision_arms"], 1);
  EXPECT_EQ(count["base_table"], 2);
  EXPECT_EQ(count["arm_above_base_plane"], 4);  // one per arm configuration
  EXPECT_EQ(count["self_collision"], 4);
  EXPECT_EQ(count["hand_above_table_plane"], 4);
  EXPECT_EQ(count["collision_arms_pick"], 1);
  EXPECT_EQ(P.num_constraints(), 81 + 6 * n_obs);  // docs/assembly.md
  // the Jacobian is sparse
  EXPECT_LT(P.jacobian_nnz(), P.num_constraints() * P.num_variables() / 4);
  // bounds: bases and joints as agreed
  // (the base boxes: the nominal poses +- 0.30 m in x and y, +- 30 degrees in yaw)
  EXPECT_DOUBLE_EQ(P.lower()[as::var_offset(as::kRA)], P.scene().robots[0].base.position.x - 0.30);
  EXPECT_DOUBLE_EQ(P.upper()[as::var_offset(as::kRB) + 1], P.scene().robots[1].base.position.y + 0.30);
  EXPECT_NEAR(P.upper()[as::var_offset(as::kRB) + 2], P.nominal_base(1)[2] + panda::kPi / 6, 1e-12);
  EXPECT_NEAR(std::abs(P.nominal_base(1)[2]), panda::kPi, 1e-12);  // B faces -x
  EXPECT_NEAR(P.lower()[as::var_offset(as::kRA) + 2], -panda::kPi / 6, 1e-12);
  {
    AssemblyOptions b;
    b.base_box_xy = -1;
    try {
      AssemblyProblem{P.scene(), b};
      ADD_FAILURE() << "a negative base box accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("assembly options: base_box_xy"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(P.lower()[as::var_offset(as::kQB2) + 3], panda::kJointLower[3]);
  // the sampling order p -> r -> t -> q
  ASSERT_EQ(P.sampling_order().size(), 10u);
  EXPECT_EQ(P.sampling_order()[0].variable, "p_1");
  EXPECT_EQ(P.sampling_order()[3].variable, "r_b");
  EXPECT_EQ(P.sampling_order()[3].parents, (std::vector<std::string>{"p_2", "r_a"}));
  EXPECT_EQ(P.sampling_order()[8].parents, (std::vector<std::string>{"r_a", "t_a", "p_1", "p_2"}));
  EXPECT_EQ(P.sampling_order()[9].parents, (std::vector<std::string>{"r_b", "t_b", "p_2", "q_a2", "r_a", "p_1"}));
}

TEST(AssemblyConstraints, ProjectedModeSeedIsFeasibleAndPerturbationsBreakTheRightBlock) {
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  const auto& x0 = feasible_solution(P);
  ASSERT_FALSE(x0.empty()) << "no mode seed of scene " << kSceneSeed << " projected to a feasible solution";
  const auto rep = check_violation(P, x0.data());
  EXPECT_LE(rep.max_violation(), kFeasibilityTolerance);
  EXPECT_TRUE(violated_families(P, x0).empty());
  // as `dgcs check` reads it: the variables by name, round-tripped exactly
  EXPECT_EQ(parse_variables_json(variables_to_json(P, x0.data()), P), x0);
  auto x = x0;
  x[as::var_offset(as::kQA1) + 3] += 0.05;  // A's elbow at its pick: the TCP leaves object 1
  EXPECT_TRUE(violated_families(P, x).count("pick_position"));
  x = x0;
  x[as::var_offset(as::kQB2) + 6] += 0.3;  // B's wrist at the assembly: orientation disagrees
  EXPECT_TRUE(violated_families(P, x).count("hold_orientation"));
  x = x0;
  x[as::var_offset(as::kRA)] += 0.05;  // A's base moves: both its keyframes' TCPs move
  EXPECT_TRUE(violated_families(P, x).count("pick_position"));
  EXPECT_TRUE(violated_families(P, x).count("hold_position"));
  {
    // object 2 slides off the contact along object 1's face normal: the T breaks, and B's hand
    // no longer holds it
    x = x0;
    const double* p1 = &x0[as::var_offset(as::kP1)];
    const Vec3d n = to_matrix(Quatd{p1[3], p1[4], p1[5], p1[6]}).col(1);
    for (int i = 0; i < 3; ++i) x[as::var_offset(as::kP2) + i] += 0.02 * n[i];
    const auto f = violated_families(P, x);
    EXPECT_TRUE(f.count("assembly_contact"));
    EXPECT_TRUE(f.count("hold_position"));
    EXPECT_FALSE(f.count("assembly_axis"));
  }
  {
    // object 2 rotated about object 1's z: no longer perpendicular to the face
    x = x0;
    const double* p1 = &x0[as::var_offset(as::kP1)];
    double* p2 = &x[as::var_offset(as::kP2)];
    const Quatd q2 = quat_axis_angle(to_matrix(Quatd{p1[3], p1[4], p1[5], p1[6]}).col(2), 0.1) *
                     Quatd{p2[3], p2[4], p2[5], p2[6]};
    p2[3] = q2.w; p2[4] = q2.x; p2[5] = q2.y; p2[6] = q2.z;
    EXPECT_TRUE(violated_families(P, x).count("assembly_axis"));
  }
  x = x0;
  for (int c = 3; c < 7; ++c) x[as::var_offset(as::kTA) + c] *= 1.01;  // t_a's quaternion not unit
  EXPECT_TRUE(violated_families(P, x).count("quat_norm"));
  x = x0;
  x[as::var_offset(as::kRB)] = 0.2;  // B's base onto the table
  EXPECT_TRUE(violated_families(P, x).count("base_table"));
  x = x0;
  x[as::var_offset(as::kRB)] = x[as::var_offset(as::kRA)] + 0.1;  // both bases in one place
  x[as::var_offset(as::kRB) + 1] = x[as::var_offset(as::kRA) + 1];
  EXPECT_TRUE(violated_families(P, x).count("base_base"));
  // B at its pick folded down in front of its base (shoulder forward at its limit, elbow
  // down): forearm and wrist below the table top's plane, inside B's own base; only that
  // block of the four arm_above_base_plane blocks breaks
  x = x0;
  {
    const double q_down[7] = {0, panda::kJointUpper[1], 0, -1.6, 0, 1.0, 0};
    std::copy(q_down, q_down + 7, x.begin() + as::var_offset(as::kQB1));
    EXPECT_TRUE(violated_families(P, x).count("arm_above_base_plane"));
    for (const auto& b : check_violation(P, x.data()).blocks)
      if (b.family == "arm_above_base_plane") {
        if (b.name == "arm_above_base_plane[b,pick]") {
          EXPECT_GT(b.max_violation, 0.05) << b.name;
        } else {
          EXPECT_LE(b.max_violation, 1e-6) << b.name;
        }
      }
  }
  // both arms' assembly configurations swapped onto one base: the arms overlap
  x = x0;
  for (int i = 0; i < 3; ++i) x[as::var_offset(as::kRB) + i] = x[as::var_offset(as::kRA) + i];
  for (int i = 0; i < 7; ++i) x[as::var_offset(as::kQB2) + i] = x[as::var_offset(as::kQA2) + i];
  EXPECT_TRUE(violated_families(P, x).count("collision_arms"));
  // object 1 (A's) moved onto B's elbow at the assembly: the held object hits the other arm
  {
    x = x0;
    panda::Kinematics<double> kb;
    forward_kinematics(&x0[as::var_offset(as::kQB2)], &x0[as::var_offset(as::kRB)], P.params().arm[1].X_mount, kb);
    for (int i = 0; i < 3; ++i) x[as::var_offset(as::kP1) + i] = kb.X_W[4].p[i];
    double before = -1, after = -1;
    for (const auto& b : check_violation(P, x0.data()).blocks)
      if (b.name == "collision_assembly[b,object_1]") before = b.max_violation;
    for (const auto& b : check_violation(P, x.data()).blocks)
      if (b.name == "collision_assembly[b,object_1]") after = b.max_violation;
    EXPECT_LE(before, 1e-6);
    EXPECT_GT(after, 0.02) << "collision_assembly[b,object_1] should break";
  }
  // a small obstacle at the assembled object 1's centre: object_clear; one at A's TCP at the
  // assembly: collision_assembly (A's hand and fingers are there)
  auto scene = P.scene();
  scene.obstacles[0].pose.position = Vec3d{x0[0], x0[1], x0[2]};
  scene.obstacles[0].size = {0.02, 0.02, 0.02};
  EXPECT_TRUE(violated_families(AssemblyProblem(scene), x0).count("object_clear"));
  panda::Kinematics<double> k;
  forward_kinematics(&x0[as::var_offset(as::kQA2)], &x0[as::var_offset(as::kRA)], P.params().arm[0].X_mount, k);
  scene.obstacles[0].pose.position = k.X_W[panda::kTcp].p;
  scene.obstacles[0].size = {0.1, 0.1, 0.1};  // wider than the gap between the fingers
  EXPECT_TRUE(violated_families(AssemblyProblem(scene), x0).count("collision_assembly"));
  // a pillar under B's elbow at its pick: collision_pick
  scene = P.scene();
  forward_kinematics(&x0[as::var_offset(as::kQB1)], &x0[as::var_offset(as::kRB)], P.params().arm[1].X_mount, k);
  const Vec3d elbow = k.X_W[4].p;
  scene.obstacles[0].pose.position = {elbow.x, elbow.y, elbow.z / 2};
  scene.obstacles[0].size = {0.05, 0.05, elbow.z};
  const AssemblyProblem P3(scene);
  EXPECT_TRUE(violated_families(P3, x0).count("collision_pick"));
}

TEST(AssemblyConstraints, JacobianMatchesCentralDifferencesAtRandomPoints) {
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  {
    // a smooth entry planted 5e-5 off (hold_position[b]'s x row, B's joint 2) is caught
    PhiloxStream r0(40, 0);
    const auto x = random_x(r0);
    int row = -1;
    for (const auto& b : P.blocks())
      if (b.name == "hold_position[b]") row = b.row;
    const int col = as::var_offset(as::kQB2) + 1, e = entry_of(P, row, col);
    ASSERT_GE(e, 0);
    EXPECT_LE(check_fd(P, x).worst, 1e-5);
    const auto planted = check_fd(P, x, [e](std::vector<double>& J) { J[e] += 5e-5; });
    EXPECT_GT(planted.worst, 4e-5);
    EXPECT_EQ(planted.where, "hold_position[b] / column " + std::to_string(col));
  }
  PhiloxStream rng(41, 0);
  int entries = 0, kinks = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const auto r = check_fd(P, random_x(rng));
    EXPECT_LE(r.worst, 1e-5) << r.where;
    entries += r.entries;
    kinks += r.kinks;
  }
  EXPECT_LT(kinks, entries / 100) << kinks << " of " << entries << " entries at a kink";
}

TEST(AssemblyConstraints, JacobianMatchesCentralDifferencesAroundAFeasibleSolutionAndNearLimits) {
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  const auto& x0 = feasible_solution(P);
  ASSERT_FALSE(x0.empty());
  PhiloxStream rng(42, 0);
  int entries = 0, kinks = 0;
  for (int trial = 0; trial < 30; ++trial) {
    auto x = x0;
    if (trial > 0)
      for (auto& v : x) v += rng.uniform(-0.005, 0.005);
    if (trial % 3 == 2) {  // a joint within 1e-3 of its limit
      const int i = int(rng.below(7));
      x[as::var_offset(as::kQA1) + i] = panda::kJointLower[i] + 1e-3;
      x[as::var_offset(as::kQB2) + i] = panda::kJointUpper[i] - 1e-3;
    }
    const auto r = check_fd(P, x);
    EXPECT_LE(r.worst, 1e-5) << r.where;
    entries += r.entries;
    kinks += r.kinks;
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
TEST(AssemblyConstraints, FloatEvaluationAgreesWithDouble) {
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  PhiloxStream rng(43, 0);
  const int m = P.num_constraints(), nnz = P.jacobian_nnz();
  std::vector<double> f(m), J(nnz);
  std::vector<float> ff(m), Jf(nnz);
  long jac_off = 0, jac_total = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const auto x = random_x(rng);
    std::vector<float> xf(x.begin(), x.end());
    P.evaluate(x.data(), f.data(), J.data());
    P.evaluate(xf.data(), ff.data(), Jf.data());
    // the tolerances: see the comment above the test
    for (int i = 0; i < m; ++i) ASSERT_NEAR(ff[i], f[i], 1e-5 * (1 + std::abs(f[i]))) << "row " << i;
    for (int e = 0; e < nnz; ++e) jac_off += !(std::abs(Jf[e] - J[e]) <= 2e-5 * (1 + std::abs(J[e])));
    jac_total += nnz;
  }
  EXPECT_EQ(jac_off, 0) << jac_off << " of " << jac_total << " float Jacobian entries differ";
}

// The problem refuses the scene, and the message names every one of `words` (the field).
static void expect_refused(const Scene& s, std::initializer_list<const char*> words, const char* what) {
  try {
    AssemblyProblem P(s);
    ADD_FAILURE() << what << ": accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    for (const char* w : words) EXPECT_NE(m.find(w), std::string::npos) << what << ": '" << m << "' lacks '" << w << "'";
  }
}

TEST(AssemblyConstraints, RefusesScenesItCannotModel) {
  const Scene good = sample_assembly_scene(kSceneSeed);
  EXPECT_NO_THROW(AssemblyProblem{good});
  auto s = good;
  s.task = "handover";
  expect_refused(s, {"task is 'handover'"}, "task");
  s = good;
  s.robots[1].mobile = false;
  expect_refused(s, {"must be mobile"}, "fixed robot");
  s = good;
  s.objects.pop_back();
  expect_refused(s, {"two objects"}, "one object");
  s = good;
  s.goals.push_back(GoalRegion{});
  expect_refused(s, {"no goal region"}, "a goal");
  s = good;
  s.objects[1].size = {0.2, 0.1, 0.09};  // fits the gripper on no axis
  s.objects[1].pose.position.z = 0.045;
  expect_refused(s, {"fits the gripper on no axis"}, "too big");
  s = good;
  s.objects[1].size = {0.2, 0.09, 0.05};  // fits the gripper on z alone: no listed mode
  s.objects[1].pose.position.z = 0.025;
  expect_refused(s, {"scene.objects[1].size", "only along its z axis"}, "z only");
  s = good;
  s.objects[0].size.z = 0.018;  // object 1's face too thin for the contact inset
  s.objects[0].pose.position.z = 0.009;
  expect_refused(s, {"too small for the contact"}, "thin bar");
  s = good;
  s.objects[1].size.y = 0.018;  // the stem's end face narrower than twice the contact inset
  expect_refused(s, {"stem", "scene.objects[1].size", "y and z sides"}, "thin stem");
  s = good;
  s.objects[1].size.z = 0.018;
  s.objects[1].pose.position.z = 0.009;
  expect_refused(s, {"stem", "scene.objects[1].size"}, "flat stem");
  s = good;
  s.obstacles.resize(as::kMaxObstacles + 1, s.obstacles[0]);
  expect_refused(s, {"at most 16 obstacles"}, "obstacles");
  // what the model assumes of the scene (mobile::check_two_robot_scene)
  s = good;
  s.table.pose.position.x = 0.1;
  expect_refused(s, {"scene.table.pose.position", "origin"}, "table moved");
  s = good;
  s.table.pose.quat_wxyz = quat_from_yaw(0.2);
  expect_refused(s, {"scene.table.pose.quat_wxyz"}, "table rotated");
  s = good;
  s.objects[0].pose.quat_wxyz = s.objects[0].pose.quat_wxyz * quat_axis_angle(Vec3d{1, 0, 0}, 0.3);
  expect_refused(s, {"scene.objects[0]", ".pose.quat_wxyz", "upright"}, "object tilted");
  s = good;
  s.objects[1].pose.position.z += 0.02;
  expect_refused(s, {"scene.objects[1]", ".pose.position.z", "rests on the table top"}, "object lifted");
  s = good;
  s.robots[0].base.position.z = 0.1;
  expect_refused(s, {"scene.robots[0]", ".base.position.z", "table top's height"}, "base raised");
  s = good;  // the table lowered with its objects: the robots' mounts are no longer at its top
  s.table.pose.position.z -= 0.3;
  for (auto& o : s.objects) o.pose.position.z -= 0.3;
  expect_refused(s, {"scene.robots[0]", ".base.position.z"}, "table lowered");
  for (auto& r : s.robots) r.base.position.z -= 0.3;  // and the mounts with it: accepted
  EXPECT_NO_THROW(AssemblyProblem{s});
}

TEST(AssemblyConstraints, ZClosingIsNotGraspableWhenAnotherAxisFits) {
  // every sampled object fits the gripper on y and z; closing along z (a finger under the object
  // at the pick, in no listed mode) is dropped, in double and float, so that grasp_axis never
  // switches to z where the TCP's y crosses the 45-degree line between y and z
  const AssemblyProblem P(sample_assembly_scene(kSceneSeed));
  for (int o = 0; o < 2; ++o) {
    EXPECT_TRUE(P.params().object[o].graspable[1]) << o;
    EXPECT_FALSE(P.params().object[o].graspable[2]) << o;
    EXPECT_FALSE(P.params_float().object[o].graspable[2]) << o;
  }
  // closing direction 50 degrees from y towards z: still the y grasp
  const Quatd q = quat_axis_angle(Vec3d{1, 0, 0}, 50 * panda::kPi / 180);
  const double t[7] = {0, 0, 0, q.w, q.x, q.y, q.z};
  EXPECT_EQ(mobile::grasp_axis(P.params().object[1], t), 1);
  const float tf[7] = {0, 0, 0, float(q.w), float(q.x), float(q.y), float(q.z)};
  EXPECT_EQ(mobile::grasp_axis(P.params_float().object[1], tf), 1);
}

TEST(AssemblyConstraints, FloatGeometryIsTheDoubleOneAtTheGraspableBoundary) {
  // a side of exactly kMaxOpening - opening_clearance = 0.075 m is graspable in double and so
  // in float (the float geometry is the double one rounded, not rebuilt from float sides)
  Scene s = sample_assembly_scene(kSceneSeed);
  s.objects[1].size.y = 0.075;
  const AssemblyProblem P(s);
  const auto& O = P.params().object[1];
  const auto& F = P.params_float().object[1];
  ASSERT_TRUE(O.graspable[1]);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(F.graspable[k], O.graspable[k]) << "axis " << k;
  EXPECT_EQ(F.n_spheres, O.n_spheres);
}
