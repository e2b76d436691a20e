// The mode-first sampling sequence of Pick-and-Place and the IK it uses for joint seeds.
#include <gtest/gtest.h>

#include <map>

#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/projector.h"
#include "dgcs/robot/panda.h"
#include "dgcs/robot/panda_ik.h"
#include "dgcs/scenes/pick_place_modes.h"
#include "dgcs/scenes/pick_place_sampler.h"

using namespace dgcs;

TEST(PandaIk, ReachesPosesOfRandomConfigurations) {
  PhiloxStream rng(51, 0);
  int converged = 0;
  const int trials = 100;
  for (int t = 0; t < trials; ++t) {
    double q[7];
    for (int i = 0; i < 7; ++i) q[i] = rng.uniform(panda::kJointLower[i] + 0.2, panda::kJointUpper[i] - 0.2);
    panda::Kinematics<double> k;
    forward_kinematics(q, static_cast<const double*>(nullptr), Posed::identity(), k);
    const panda::IkResult r = panda::solve_tcp_ik(Posed::identity(), k.X_W[panda::kTcp], panda::kReady);
    if (!r.converged) continue;
    ++converged;
    panda::Kinematics<double> k2;
    forward_kinematics(r.q, static_cast<const double*>(nullptr), Posed::identity(), k2);
    EXPECT_LE(norm(k2.X_W[panda::kTcp].p - k.X_W[panda::kTcp].p), 1e-6);
    for (int i = 0; i < 7; ++i) {
      EXPECT_GE(r.q[i], panda::kJointLower[i]);
      EXPECT_LE(r.q[i], panda::kJointUpper[i]);
    }
  }
  // from the ready pose alone, without restarts, most random poses are reached
  EXPECT_GE(converged, trials * 6 / 10);
}

TEST(PickPlaceModes, SeedsAreInTheirModeAndSatisfyTheKinematics) {
  int all_ok = 0, all_total = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const PickPlaceProblem P(sample_pick_place_scene(seed));
    const auto modes = pick_place_modes(P);
    ASSERT_GE(modes.size(), 6u);  // two graspable axes at least (x, y: <= 7 cm)
    PhiloxStream rng(seed, 77);
    int kinematic_ok = 0, total = 0;
    for (const auto& mode : modes)
      for (int i = 0; i < 3; ++i) {
        const auto x = sample_pick_place_seed(P, mode, rng);
        EXPECT_EQ(classify_pick_place_mode(P, x.data()), mode) << mode.label();
        const auto rep = check_violation(P, x.data());
        for (const auto& b : rep.blocks) {
          // by construction: unit quaternions, resting in the goal region, a grasp on the faces
          if (b.family == "p_quat_norm" || b.family == "t_quat_norm" || b.family == "place_upright" ||
              b.family == "place_height" || b.family == "place_in_goal" || b.family == "grasp_axis" ||
              b.family == "grasp_center" || b.family == "grasp_on_face") {
            EXPECT_LE(b.max_violation, 1e-9) << b.name << " in " << mode.label();
          }
        }
        bool kin = true;
        for (const auto& b : rep.blocks)
          if (b.family.find("position") != std::string::npos || b.family.find("orientation") != std::string::npos)
            kin = kin && b.max_violation < 1e-5;
        kinematic_ok += kin;
        ++total;
      }
    // the IK reaches both TCP poses for many seeds; some modes' poses are out of reach (most
    // flipped placements need the gripper under the object at the place)
    EXPECT_GE(kinematic_ok, total / 5) << "scene " << seed;
    all_ok += kinematic_ok;
    all_total += total;
  }
  EXPECT_GE(all_ok, all_total / 3);
}

TEST(PickPlaceModes, ProjectionFromModeSeedsReachesSeveralModes) {
  const PickPlaceProblem P(sample_pick_place_scene(2));
  PhiloxStream rng(2, 78);
  Projector proj;
  std::map<std::string, int> feasible_by_mode;
  int feasible = 0, total = 0;
  for (const auto& mode : pick_place_modes(P)) {
    if (mode.flipped) continue;  // mostly out of reach; slow to fail (keeps the test short)
    for (int i = 0; i < 2; ++i) {
      const auto r = proj.project(P, sample_pick_place_seed(P, mode, rng));
      ++total;
      if (!r.feasible) continue;
      ++feasible;
      feasible_by_mode[classify_pick_place_mode(P, r.x.data()).label()]++;
    }
  }
  std::string seen;
  for (const auto& [m, c] : feasible_by_mode) seen += m + ": " + std::to_string(c) + "; ";
  EXPECT_GE(feasible_by_mode.size(), 3u) << seen;
  EXPECT_GE(feasible, total / 5) << seen;
}
