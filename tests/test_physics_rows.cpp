// The physics rows of issue 12 ("what a feasible solution must also satisfy"): each detects a
// configuration that violates it and accepts its counterpart. Jacobians against central
// differences and float against double: tests/test_mobile_rows.cpp (the shared rows) and each
// task's constraint test (the assembled problems, every block).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "dgcs/problem/assembly_problem.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/mobile_rows.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/handover_task.h"
#include "dgcs/scenes/pick_place_modes.h"
#include "dgcs/scenes/task.h"
#include "fixtures.h"

using namespace dgcs;

namespace {

// The largest raw phi of the blocks named `name` (exactly) at x.
double block_max(const Problem& P, const std::vector<double>& x, const std::string& name) {
  const ViolationReport r = check_violation(P, x.data());
  for (const auto& b : r.blocks)
    if (b.name == name) return b.max_value;
  ADD_FAILURE() << "no block " << name;
  return 0;
}

double self_row(const double* q) {
  const auto A = mobile::make_arm_geom<double>(Posed::identity());
  panda::Kinematics<double> k;
  forward_kinematics(q, static_cast<const double*>(nullptr), Posed::identity(), k);
  double f;
  mobile::arm_self_row(A, k, 0.04, 0.0, &f, static_cast<double*>(nullptr), 7, -1, 0);
  return f;
}

}  // namespace

TEST(PhysicsRows, SelfCollisionKnowsTheReadyPoseAndFoldedArms) {
  // the ready pose: 8.5 cm between the nearest spheres of pairs that can touch
  EXPECT_LT(self_row(panda::kReady), -0.08);
  // folded arms that hit themselves: the elbow (joint 4) near its -3.07 limit brings the
  // forearm and hand onto the shoulder and the base
  const double folded[3][7] = {{0, -1.76, 0, -3.07, 0, 0, 0},      // hand down onto link0 / link1
                               {0, 0.5, 0, -3.0, 0, 0.5, 0},       // forearm onto the upper arm
                               {0, 1.7, 0, -3.0, 0, 3.7, 0}};      // hand folded onto the upper arm
  for (const auto& q : folded) EXPECT_GT(self_row(q), 0.03) << q[1] << " " << q[3] << " " << q[5];
  // the pairs left out never touch: adjacent links overlap at every configuration, and
  // including them would make the ready pose "self-colliding"
  EXPECT_EQ(mobile::self_collision_partners(5), 0);
  EXPECT_EQ(mobile::self_collision_partners(0) & ((1 << 1) | (1 << 2)), 0);
  // every task has the rows, satisfied at the ready pose
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    const TaskSpec& spec = task_spec(task);
    const auto P = spec.make_problem(spec.sample_scene(3));
    auto x = spec.reference_point(*P);
    int rows = 0;
    for (const auto& v : P->variables())
      if (v.kind == "joints")
        for (int i = 0; i < 7; ++i) x[size_t(v.offset + i)] = panda::kReady[i];
    for (const auto& b : P->blocks())
      if (b.family == "self_collision") {
        ++rows;
        EXPECT_LT(block_max(*P, x, b.name), 0) << task << " " << b.name;
      }
    EXPECT_EQ(rows, std::string(task) == "pick-place" ? 2 : 4) << task;
    // fold the first configuration: its self-collision row is violated
    for (const auto& v : P->variables())
      if (v.kind == "joints") {
        for (int i = 0; i < 7; ++i) x[size_t(v.offset + i)] = folded[0][i];
        break;
      }
    double worst = -1;
    for (const auto& b : P->blocks())
      if (b.family == "self_collision") worst = std::max(worst, block_max(*P, x, b.name));
    EXPECT_GT(worst, 0.03) << task;
  }
}

TEST(PhysicsRows, TheWholeFootprintMustLieInTheGoal) {
  const auto ex = test::hand_made_pick_place();
  const PickPlaceProblem P(ex.scene);
  auto x = ex.x;
  EXPECT_LE(block_max(P, x, "place_in_goal"), 1e-9);
  // move the placement along the goal's x until the centre is 5 mm inside the goal's edge: the
  // footprint pokes out (the centre rows of before would have passed)
  const auto& G = P.params().X_WG;
  const double gx = P.params().goal_half[0];
  const Vec3d u{gx - 0.005, 0, 0};
  const Vec3d w = G.R * u + G.p;
  x[0] = w.x;
  x[1] = w.y;
  EXPECT_GT(block_max(P, x, "place_in_goal"), 0.005);
}

// Handover: the same rows (the whole footprint, not the centre); its mode seeds keep the
// footprint inside, and a centre 5 mm inside the goal's edge is refused.
TEST(PhysicsRows, TheWholeFootprintMustLieInTheGoalOnHandover) {
  for (std::uint64_t seed : {0ull, 3ull, 7ull}) {
    const HandoverProblem P(sample_handover_scene(seed));
    const auto modes = handover_modes(P);
    ASSERT_FALSE(modes.empty());
    PhiloxStream rng(seed, 0x600Dull);
    auto x = sample_handover_seed(P, modes[0], rng);
    EXPECT_LE(block_max(P, x, "place_in_goal"), 1e-9) << seed;
    const int p = P.variable("p").offset;
    const auto& G = P.params().X_WG;
    const Vec3d w = G.R * Vec3d{P.params().goal_half[0] - 0.005, 0, 0} + G.p;
    x[size_t(p)] = w.x;
    x[size_t(p) + 1] = w.y;
    // the footprint's extent along the goal's x is at least the object's smaller half side (15 mm)
    EXPECT_GT(block_max(P, x, "place_in_goal"), 0.005) << seed;
  }
}

TEST(PhysicsRows, PickPlaceHasNoZClosingGraspsOnAnObjectThatFitsOtherwise) {
  const TaskSpec& spec = task_spec("pick-place");
  int fits_z = 0;
  for (std::uint64_t s = 1; s <= 20; ++s) {
    const Scene scene = spec.sample_scene(s);
    const PickPlaceProblem P(scene);
    fits_z += scene.objects[0].size.z <= panda::kMaxOpening - 0.005;
    EXPECT_FALSE(P.params().graspable[2]) << "scene " << s;
    EXPECT_FALSE(P.params_float().graspable[2]);
    for (const auto& m : pick_place_modes(P)) EXPECT_NE(m.grasp_axis, 2) << "scene " << s;
  }
  EXPECT_GT(fits_z, 0) << "some objects would fit the gripper along z";
  // an object that fits only along z is refused, naming why
  Scene scene = spec.sample_scene(1);
  scene.objects[0].size = {0.12, 0.12, 0.05};
  scene.objects[0].pose.position.z = scene.table.pose.position.z + scene.table.size.z / 2 + 0.025;
  try {
    PickPlaceProblem P(scene);
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("only along its z"), std::string::npos) << e.what();
  }
}

TEST(PhysicsRows, PickPlaceArmLinksClearTheHeldObjectAndThePlacedObjectsCorners) {
  const auto ex = test::hand_made_pick_place();
  const PickPlaceProblem P(ex.scene);
  auto x = ex.x;
  const std::string obj = "collision_place_object[" + ex.scene.objects[0].name + "]";
  EXPECT_LT(block_max(P, x, obj), 0);
  // the object held where the arm's link4 is at the place: the links row catches it
  // (also a regression test of a GCC 12 -O3 miscompile: inlined here, the frames after the call
  // read as before it; CMakeLists.txt turns -fipa-modref off for GCC < 13)
  panda::Kinematics<double> k{};
  forward_kinematics(&x[21], static_cast<const double*>(nullptr), P.params().X_W_base, k);
  const Vec3d c = k.X_W[4].p;
  x[0] = c.x; x[1] = c.y; x[2] = c.z;
  EXPECT_GT(block_max(P, x, obj), 0.02);
  // a corner of the placed object 3 mm into an obstacle (the spheres alone stay out of it)
  if (ex.scene.obstacles.empty()) GTEST_SKIP() << "the hand-made scene has no obstacle";
  x = ex.x;
  const auto& ob = P.params().obstacles[0];
  const Vec3d h = P.params().object_half;
  const double d = std::hypot(h.x, h.y), corner_angle = std::atan2(h.y, h.x);
  // in the obstacle's frame: the corner (h.x, h.y) points along -x, at x = half_x - 3 mm
  const double yaw_obstacle = std::atan2(ob.X_WB.R.m[1][0], ob.X_WB.R.m[0][0]);
  const Quatd q = quat_from_yaw(yaw_obstacle + panda::kPi - corner_angle);
  const Vec3d centre_O{ob.half_size.x + d - 0.003, 0, 0};
  Vec3d centre = ob.X_WB.R * centre_O + ob.X_WB.p;
  centre.z = P.params().table_top_z + h.z;
  x[0] = centre.x; x[1] = centre.y; x[2] = centre.z;
  x[3] = q.w; x[4] = q.x; x[5] = q.y; x[6] = q.z;
  const std::string clear = "object_place_clear[" + ex.scene.obstacles[0].name + "]";
  EXPECT_GT(block_max(P, x, clear), 0.01 + 0.003 - 1e-6);
}

TEST(PhysicsRows, HandStaysAboveTheTableTopPlaneOutOfTheBases) {
  // a mobile arm whose hand reaches down beside the table, into its own or the other's base
  // volume (a disc standing up to the table top's plane): the hand row catches it while the
  // link2-link7 row (arm_above_base_plane) may not
  const auto A = mobile::make_arm_geom<double>(Posed::identity());
  PhiloxStream rng(12, 0);
  int found = 0;
  for (int trial = 0; trial < 4000 && found < 5; ++trial) {
    double q[7];
    for (int i = 0; i < 7; ++i) q[i] = rng.uniform(panda::kJointLower[i], panda::kJointUpper[i]);
    const double r[3] = {0, 0, 0};
    panda::Kinematics<double> k;
    mobile::mobile_fk(A, r, q, k);
    double links, hand;
    mobile::arm_above_plane_row(A, k, mobile::kAbovePlaneBodies, 0.04, 0.0, 0.01, &links, static_cast<double*>(nullptr), 10, 0, 3);
    mobile::arm_above_plane_row(A, k, mobile::kHandBodies, 0.04, 0.0, 0.0, &hand, static_cast<double*>(nullptr), 10, 0, 3);
    if (links > 0) continue;  // links 2-7 above the plane
    if (hand <= 0.02) continue;
    ++found;
    // the lowest hand sphere really is below the plane by the row's value
    double lowest = 1e9;
    for (int s = 0; s < panda::kNumSpheres; ++s)
      if (mobile::kHandBodies & (1 << panda::kSpheres[s].body))
        lowest = std::min(lowest, mobile::arm_sphere_world(A, k, s, 0.04).z - panda::kSpheres[s].radius);
    EXPECT_NEAR(hand, -lowest, 1e-12);
  }
  EXPECT_EQ(found, 5) << "configurations with the links above the plane and the hand 2 cm below it";
  // every task has the rows
  for (const char* task : {"pick-place", "handover", "assembly"}) {
    const TaskSpec& spec = task_spec(task);
    const auto P = spec.make_problem(spec.sample_scene(2));
    int rows = 0;
    for (const auto& b : P->blocks()) rows += b.family == "hand_above_table_plane";
    EXPECT_EQ(rows, std::string(task) == "pick-place" ? 2 : 4) << task;
  }
}

TEST(PhysicsRows, AssemblyArmsClearEachOtherAtThePicks) {
  const TaskSpec& spec = task_spec("assembly");
  const auto P = spec.make_problem(spec.sample_scene(6));
  auto x = spec.reference_point(*P);
  const int ra = P->variable("r_a").offset, rb = P->variable("r_b").offset;
  const int qa = P->variable("q_a1").offset, qb = P->variable("q_b1").offset;
  for (int i = 0; i < 7; ++i) x[size_t(qa + i)] = x[size_t(qb + i)] = panda::kReady[i];
  // the bases 2 m apart: clear
  x[size_t(ra)] = -1.0; x[size_t(ra + 1)] = 0; x[size_t(ra + 2)] = 0;
  x[size_t(rb)] = 1.0; x[size_t(rb + 1)] = 0; x[size_t(rb + 2)] = 0;
  EXPECT_LT(block_max(*P, x, "collision_arms_pick"), 0);
  // B's base 20 cm beside A's, both at the ready pose: the arms overlap
  x[size_t(rb)] = -1.0; x[size_t(rb + 1)] = 0.2;
  EXPECT_GT(block_max(*P, x, "collision_arms_pick"), 0.05);
}
