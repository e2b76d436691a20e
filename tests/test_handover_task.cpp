// The Handover scene distribution (handover_sampler.h) and sampling sequence (handover_task.h):
// determinism and golden values, the documented properties over many seeds (the numbers of
// docs/handover.md written out here on purpose), the modes a problem admits, seeds inside their
// mode, the Rand reference, and mode seeds of a fixed scene that project to feasible solutions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/scene_json.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/projector.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/handover_task.h"

using namespace dgcs;
namespace ho = dgcs::handover;

namespace {

std::vector<Vec3d> corners(const PoseWxyz& pose, double sx, double sy) {
  const Posed X = pose.to_pose();
  std::vector<Vec3d> c;
  for (double ex : {-0.5, 0.5})
    for (double ey : {-0.5, 0.5}) c.push_back(X * Vec3d{ex * sx, ey * sy, 0});
  return c;
}
bool on_table(const std::vector<Vec3d>& pts) {
  for (const auto& p : pts)
    if (std::fabs(p.x) > 0.4 + 1e-12 || std::fabs(p.y) > 0.8 + 1e-12) return false;
  return true;
}
double dist_xy(const Vec3d& a, const Vec3d& b) { return std::hypot(a.x - b.x, a.y - b.y); }

}  // namespace

TEST(HandoverSampler, SameSeedSameSceneAndGoldenValues) {
  for (std::uint64_t seed : {0ull, 1ull, 99ull, 0xFFFFFFFFFFFFFFFFull})
    EXPECT_EQ(scene_to_json(sample_handover_scene(seed)), scene_to_json(sample_handover_scene(seed))) << seed;
  EXPECT_NE(scene_to_json(sample_handover_scene(1)), scene_to_json(sample_handover_scene(2)));
  // golden values: a change in the order of the draws changes these
  const Scene s = sample_handover_scene(0);
  EXPECT_DOUBLE_EQ(s.objects[0].size.x, 0.050660120546825324);
  EXPECT_DOUBLE_EQ(s.objects[0].pose.position.y, 0.55515995327472956);
  EXPECT_DOUBLE_EQ(s.goals[0].pose.position.x, 0.19853007470312262);
  EXPECT_EQ(s.obstacles.size(), 3u);
  EXPECT_DOUBLE_EQ(s.obstacles[0].pose.position.y, -0.085641412456774146);
  const Scene s1 = sample_handover_scene(1);
  EXPECT_DOUBLE_EQ(s1.objects[0].pose.position.x, -0.15133023714472105);
  EXPECT_EQ(s1.obstacles.size(), 5u);
}

TEST(HandoverSampler, DocumentedPropertiesHoldOverManySeeds) {
  std::set<int> sides, counts;
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    const Scene s = sample_handover_scene(seed);
    ASSERT_EQ(s.task, "handover");
    EXPECT_EQ(s.seed, seed);
    ASSERT_EQ(s.robots.size(), 2u);
    ASSERT_EQ(s.objects.size(), 1u);
    ASSERT_EQ(s.goals.size(), 1u);
    EXPECT_EQ(s.robots[0].name, "robot_a");
    EXPECT_EQ(s.robots[1].name, "robot_b");
    for (const auto& r : s.robots) {
      EXPECT_TRUE(r.mobile);
      EXPECT_EQ(r.model, "panda");
      EXPECT_EQ(r.base.position.z, 0.0);
    }
    const Box& o = s.objects[0];
    const Vec3d po = o.pose.position, pg = s.goals[0].pose.position;
    // the object on A's side in one half, the goal on B's side in the other
    EXPECT_GE(po.x, -0.28);
    EXPECT_LE(po.x, -0.05);
    EXPECT_GE(std::fabs(po.y), 0.30);
    EXPECT_LE(std::fabs(po.y), 0.65);
    EXPECT_GE(pg.x, 0.05);
    EXPECT_LE(pg.x, 0.25);
    EXPECT_GE(std::fabs(pg.y), 0.30);
    EXPECT_LE(std::fabs(pg.y), 0.60);
    EXPECT_LT(po.y * pg.y, 0);
    sides.insert(po.y > 0);
    EXPECT_GE(dist_xy(po, pg), 0.6);
    EXPECT_DOUBLE_EQ(po.z, o.size.z / 2);  // upright on the table
    EXPECT_TRUE(on_table(corners(o.pose, o.size.x, o.size.y)));
    EXPECT_TRUE(on_table(corners(s.goals[0].pose, s.goals[0].size[0], s.goals[0].size[1])));
    // the nominal bases: A at x = -0.7 level with the object facing +x, B at 0.7 level with the goal
    EXPECT_DOUBLE_EQ(s.robots[0].base.position.x, -0.70);
    EXPECT_DOUBLE_EQ(s.robots[0].base.position.y, po.y);
    EXPECT_DOUBLE_EQ(s.robots[1].base.position.x, 0.70);
    EXPECT_DOUBLE_EQ(s.robots[1].base.position.y, pg.y);
    EXPECT_NEAR(s.robots[1].base.quat_wxyz.z, 1.0, 1e-15);
    counts.insert(int(s.obstacles.size()));
    for (size_t i = 0; i < s.obstacles.size(); ++i) {
      const Box& b = s.obstacles[i];
      EXPECT_TRUE(on_table(corners(b.pose, b.size.x, b.size.y)));
      const double rb = std::hypot(b.size.x, b.size.y) / 2;
      EXPECT_GE(dist_xy(b.pose.position, po) - rb - std::hypot(o.size.x, o.size.y) / 2, 0.05 - 1e-12);
      EXPECT_GE(dist_xy(b.pose.position, pg) - rb - std::hypot(s.goals[0].size[0], s.goals[0].size[1]) / 2, 0.03 - 1e-12);
      for (size_t j = 0; j < i; ++j)
        EXPECT_GE(dist_xy(b.pose.position, s.obstacles[j].pose.position) - rb -
                      std::hypot(s.obstacles[j].size.x, s.obstacles[j].size.y) / 2,
                  0.01 - 1e-12);
    }
    if (seed < 40) {
      EXPECT_EQ(scene_to_json(parse_scene_json(scene_to_json(s))), scene_to_json(s));  // the loader's rules
      EXPECT_NO_THROW(HandoverProblem{s});
    }
  }
  EXPECT_EQ(sides.size(), 2u);
  EXPECT_EQ(counts, (std::set<int>{3, 4, 5}));
}

TEST(HandoverModes, CodesLabelsAndAdmittedModes) {
  std::set<std::string> labels;
  for (int c = 0; c < kHandoverModeCodes; ++c) {
    const HandoverMode m = decode_handover_mode(c);
    EXPECT_EQ(m.code(), c);
    EXPECT_TRUE(labels.insert(m.label()).second);
  }
  EXPECT_THROW(decode_handover_mode(kHandoverModeCodes), Error);
  EXPECT_EQ(decode_handover_mode(HandoverMode{{1, 2, -1}, {0, 1, 1}}.code()).label(),
            "A: grasp=y approach=-z  B: grasp=x approach=+y");
  for (std::uint64_t seed : {0, 1, 2, 3, 7}) {
    const HandoverProblem P(sample_handover_scene(seed));
    const auto modes = handover_modes(P);
    EXPECT_GE(modes.size(), 20u) << seed;
    std::set<int> codes;
    for (const auto& m : modes) {
      EXPECT_TRUE(codes.insert(m.code()).second);
      for (const HandoverGrasp& g : {m.a, m.b}) {
        EXPECT_LT(g.grasp_axis, 2);  // fingers never close along the object's vertical
        EXPECT_TRUE(P.params().object.graspable[g.grasp_axis]);
        EXPECT_NE(g.approach_axis, g.grasp_axis);
      }
      EXPECT_FALSE(m.a.approach_axis == 2 && m.a.approach_sign > 0);  // not from below at the pick
      EXPECT_FALSE(m.a.same_side(m.b));
    }
  }
  // a flat object that fits the gripper only along its z (z-closing modes would be all there
  // is, and none is feasible): refused by the problem (test_handover_constraints.cpp)
  Scene flat = sample_handover_scene(0);
  flat.objects[0].size = {0.10, 0.12, 0.05};
  flat.objects[0].pose.position.z = 0.025;
  EXPECT_THROW(HandoverProblem{flat}, Error);
}

TEST(HandoverModes, SeedsAreInsideTheirModeAndTheBoundsAndTheReferenceIsValid) {
  const HandoverProblem P(sample_handover_scene(6));
  const auto modes = handover_modes(P);
  auto inside = [&](const std::vector<double>& x, const std::string& what) {
    ASSERT_EQ(int(x.size()), P.num_variables());
    for (int k = 0; k < P.num_variables(); ++k) {
      EXPECT_GE(x[k], P.lower()[k]) << what << " [" << k << "]";
      EXPECT_LE(x[k], P.upper()[k]) << what << " [" << k << "]";
    }
    for (int v : {ho::kPh, ho::kP, ho::kTa, ho::kTb}) {
      const double* q = x.data() + ho::var_offset(v) + 3;
      EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-12) << what;
    }
  };
  for (size_t i = 0; i < modes.size(); ++i) {
    PhiloxStream r1(3, i), r2(3, i);
    const auto x = sample_handover_seed(P, modes[i], r1);
    EXPECT_EQ(x, sample_handover_seed(P, modes[i], r2));
    inside(x, modes[i].label());
    EXPECT_EQ(classify_handover_mode(P, x.data()).code(), modes[i].code()) << modes[i].label();
    // the seed satisfies the grasp and placement rows exactly (only kinematics and collisions are left)
    const std::set<std::string> exact = {"quat_norm", "grasp_axis", "grasp_center", "grasp_on_face",
                                         "place_upright", "place_height", "place_in_goal"};
    for (const auto& b : check_violation(P, x.data()).blocks) {
      if (exact.count(b.family)) {
        EXPECT_LE(b.max_violation, 1e-9) << modes[i].label() << ": " << b.name;
      }
    }
  }
  const auto ref = handover_reference(P);
  inside(ref, "reference");
  EXPECT_EQ(ref[ho::var_offset(ho::kRa)], P.nominal_base(0)[0]);
  EXPECT_NEAR(ref[ho::var_offset(ho::kRb) + 2], panda::kPi, 1e-12);
  PhiloxStream rng(1, 1);
  EXPECT_THROW(sample_handover_seed(P, HandoverMode{{1, 1, -1}, {1, 0, 1}}, rng), Error);  // approach = grasp axis
}

TEST(HandoverModes, ModeSeedsOfAFixedSceneProjectToFeasibleSolutions) {
  // 8 seeds over different modes of scene 0, Ipopt without a time budget (deterministic); on the
  // 2-core dev machine 10 scenes x 16 seeds gave 123/160 feasible (docs/handover.md)
  const HandoverProblem P(sample_handover_scene(0));
  const auto modes = handover_modes(P);
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  Projector proj(opt);
  int feasible = 0, same_mode = 0;
  for (int i = 0; i < 8; ++i) {
    PhiloxStream rng(11, std::uint64_t(i));
    const HandoverMode m = modes[size_t(i * 3) % modes.size()];
    const auto r = proj.project(P, sample_handover_seed(P, m, rng));
    if (!r.feasible) continue;
    ++feasible;
    EXPECT_LE(check_violation(P, r.x.data()).max_violation(), kFeasibilityTolerance);
    same_mode += classify_handover_mode(P, r.x.data()).code() == m.code();
  }
  RecordProperty("feasible_of_8", feasible);
  // 6 of 8 measured (docs/handover.md): a threefold regression (2) or a halving (3) fails
  EXPECT_GE(feasible, 4);
  EXPECT_GE(same_mode, feasible - 1) << "projection should mostly stay in the seed's mode";
}

TEST(HandoverModes, DegenerateNominalPosesGiveFiniteSeedsAndAFilteredModeList) {
  // B's nominal base on A's: the two approach directions coincide (perpendicular modes divided
  // by a zero vector and gave NaN seeds); every mode's seed is finite now
  Scene s = sample_handover_scene(0);
  s.robots[1].base = s.robots[0].base;
  const HandoverProblem P(s);
  const auto modes = handover_modes(P);
  ASSERT_FALSE(modes.empty());
  for (size_t i = 0; i < modes.size(); ++i) {
    PhiloxStream rng(21, i);
    const auto x = sample_handover_seed(P, modes[i], rng);
    for (int k = 0; k < P.num_variables(); ++k) ASSERT_TRUE(std::isfinite(x[k])) << modes[i].label() << " [" << k << "]";
  }
  // the object at A's nominal x, y: the far-side filter has no direction from A to the object
  // and admitted every mode; A's heading stands in, so the list is the one of A 0.3 m behind
  // the object along its heading
  Scene on = sample_handover_scene(0), behind = on;
  const Vec3d o = on.objects[0].pose.position;
  on.robots[0].base.position = {o.x, o.y, 0.0};
  behind.robots[0].base.position = {o.x - 0.3, o.y, 0.0};  // yaw 0: heading +x
  auto codes = [](const Scene& sc) {
    std::vector<int> c;
    for (const auto& m : handover_modes(HandoverProblem(sc))) c.push_back(m.code());
    return c;
  };
  const auto c_on = codes(on), c_behind = codes(behind);
  EXPECT_EQ(c_on, c_behind);
  // and it does filter: admitting A from every side would list more
  std::set<int> sides_a;
  for (const auto& m : handover_modes(HandoverProblem(on))) sides_a.insert(m.a.approach_axis * 2 + (m.a.approach_sign > 0));
  EXPECT_LT(sides_a.size(), 5u);
}

TEST(HandoverModes, ReferenceGraspsCloseAlongAGraspableAxis) {
  // the usual objects: y, or x where y does not fit (an object that fits only along its z is
  // refused now: test_handover_constraints.cpp)
  for (const Vec3d size : {Vec3d{0.05, 0.06, 0.10}, Vec3d{0.05, 0.09, 0.10}, Vec3d{0.09, 0.05, 0.07}}) {
    Scene s = sample_handover_scene(0);
    s.objects[0].size = size;
    s.objects[0].pose.position.z = size.z / 2;
    const HandoverProblem P(s);
    const auto& O = P.params().object;
    const auto ref = handover_reference(P);
    for (int v : {ho::kTa, ho::kTb}) {
      const double* t = ref.data() + ho::var_offset(v);
      const int k = mobile::grasp_axis(O, t);
      EXPECT_TRUE(O.graspable[k]);
      // the fingers close along that axis: the closing direction is +-e_k
      const Vec3d y = to_matrix(Quatd{t[3], t[4], t[5], t[6]}).col(1);
      EXPECT_NEAR(std::abs(y[k]), 1.0, 1e-12) << "size " << size.x << " " << size.y << " " << size.z;
    }
    const int ka = mobile::grasp_axis(O, ref.data() + ho::var_offset(ho::kTa));
    EXPECT_EQ(ka, O.graspable[1] ? 1 : (O.graspable[0] ? 0 : 2));
    for (const auto& b : check_violation(P, ref.data()).blocks)
      if (b.family == "grasp_axis" || b.family == "grasp_center" || b.family == "grasp_on_face") {
        EXPECT_LE(b.max_violation, 1e-12) << b.name << " size " << size.x << " " << size.y << " " << size.z;
      }
  }
}

// For the docs (docs/handover.md, "Measured"): mode seeds of scenes 1000-1009 (16 a scene,
// modes round-robin from a scene-dependent start, PhiloxStream(1000 + s, i)), the paper's Rand
// (rand_seeds around the reference) and Rand Data (a pool of feasible mode-seed solutions of
// scenes 2000-2009) on the same scenes; no time budget, 2 workers. DGCS_HO_SCENES overrides 10.
TEST(HandoverModes, DISABLED_SeedRandAndRandDataSuccessRate) {
  const char* v = std::getenv("DGCS_HO_SCENES");
  const int n_scenes = v ? std::atoi(v) : 10, n_seeds = 16;
  const TaskSpec& T = handover_task();
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  auto mode_seeds = [&](const Problem& P, std::uint64_t scene) {
    const auto codes = T.modes(P);
    std::vector<std::vector<double>> seeds;
    for (int i = 0; i < n_seeds; ++i) {
      PhiloxStream rng(scene, std::uint64_t(i));
      seeds.push_back(T.mode_seed(P, codes[(scene + std::uint64_t(i)) % codes.size()], rng));
    }
    return seeds;
  };
  std::vector<std::vector<double>> pool;
  for (int s = 0; s < n_scenes; ++s) {
    const auto P = T.make_problem(T.sample_scene(2000 + s, Difficulty::kEasy));
    for (const auto& r : project_all(*P, mode_seeds(*P, 2000 + s), 2, opt))
      if (r.feasible) pool.push_back(r.x);
  }
  std::printf("Rand Data pool: %zu solutions of scenes 2000-%d\n", pool.size(), 1999 + n_scenes);
  int ok[3] = {0, 0, 0}, total = 0;
  double ms[3] = {0, 0, 0};
  for (int s = 0; s < n_scenes; ++s) {
    const auto P = T.make_problem(T.sample_scene(1000 + s, Difficulty::kEasy));
    const std::vector<std::vector<double>> sets[3] = {
        mode_seeds(*P, 1000 + s), rand_seeds(*P, T.reference_point(*P), std::uint64_t(s), n_seeds),
        rand_data_seeds(pool, P->num_variables(), std::uint64_t(s), n_seeds)};
    int scene_ok[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      std::fflush(stdout);
      for (const auto& r : project_all(*P, sets[k], 2, opt)) {
        scene_ok[k] += r.feasible;
        ms[k] += r.wall_ms;
      }
      ok[k] += scene_ok[k];
    }
    total += n_seeds;
    std::printf("scene %d: mode seeds %d / %d, Rand %d / %d, Rand Data %d / %d\n", 1000 + s, scene_ok[0], n_seeds,
                scene_ok[1], n_seeds, scene_ok[2], n_seeds);
  }
  const char* name[3] = {"mode seeds", "Rand", "Rand Data"};
  for (int k = 0; k < 3; ++k)
    std::printf("%s total: %d / %d feasible (%.1f %%), mean solve %.1f ms\n", name[k], ok[k], total,
                100.0 * ok[k] / total, ms[k] / total);
}
