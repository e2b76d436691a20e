// The Ipopt projection (projector.h): convergence from a perturbed hand-made Pick-and-Place
// solution, staying put at an exact solution, and failures (NaN, exceptions, infeasible
// problems, time budget) reported as results, never thrown.
#include <gtest/gtest.h>

#include <cmath>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/projector.h"
#include "fixtures.h"
#include "projection_test_problems.h"

using namespace dgcs;

namespace {

double dist(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}

TEST(ProjectionIpopt, PerturbedHandMadeSolutionConverges) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  for (HessianMode h : {HessianMode::kLimitedMemory, HessianMode::kObjectiveOnly}) {
    ProjectionOptions opt;
    opt.hessian = h;
    Projector proj(opt);
    PhiloxStream rng(31, 0);
    for (int trial = 0; trial < 5; ++trial) {
      auto seed = hm.x;
      for (auto& v : seed) v += 0.005 * rng.normal();
      ASSERT_GT(check_violation(P, seed.data()).max_violation(), 1e-4);
      const ProjectionResult r = proj.project(P, seed);
      EXPECT_TRUE(r.feasible) << "hessian " << int(h) << " trial " << trial << ": " << r.status_name() << " viol "
                              << r.max_violation << " " << r.error;
      EXPECT_LE(r.max_violation, kFeasibilityTolerance);
      EXPECT_EQ(r.max_violation, check_violation(P, r.x.data()).max_violation());
      EXPECT_TRUE(r.status == 0 || r.status == 1) << r.status_name();
      EXPECT_GT(r.iterations, 0);
      EXPECT_TRUE(r.error.empty()) << r.error;
      // a projection: not farther from the seed than the known solution is
      EXPECT_LE(r.objective, dist(seed, hm.x) * dist(seed, hm.x) * (1 + 1e-6) + 1e-12);
    }
  }
}

TEST(ProjectionIpopt, ExactSolutionStaysPut) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  ASSERT_LE(check_violation(P, hm.x.data()).max_violation(), kFeasibilityTolerance);
  const ProjectionResult r = project(P, hm.x);
  EXPECT_TRUE(r.feasible) << r.status_name() << " " << r.error;
  EXPECT_LT(dist(r.x, hm.x), 1e-5);
}

TEST(ProjectionIpopt, SameSeedSameResultBitForBit) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  auto seed = hm.x;
  PhiloxStream rng(32, 0);
  for (auto& v : seed) v += 0.02 * rng.normal();
  Projector proj;
  const auto a = proj.project(P, seed);
  (void)proj.project(P, hm.x);  // another solve in between
  const auto b = proj.project(P, seed);
  const auto c = project(P, seed);  // a fresh Ipopt
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.x, c.x);
  EXPECT_EQ(a.iterations, c.iterations);
  EXPECT_EQ(a.status, c.status);
}

TEST(ProjectionIpopt, CheapProblemConverges) {
  const test::SphereProblem P(3);
  const auto r = project(P, {0.5, 2.0, -1.0});
  EXPECT_TRUE(r.feasible) << r.status_name();
  EXPECT_EQ(r.status, 0);
  EXPECT_NEAR(r.x[0] * r.x[0] + r.x[1] * r.x[1] + r.x[2] * r.x[2], 1.0, 1e-8);
}

TEST(ProjectionIpopt, NaNIsReportedNotThrown) {
  const test::SphereProblem P(3, test::Misbehave::kNaN);
  ProjectionResult r;
  ASSERT_NO_THROW(r = project(P, {0.5, 2.0, -1.0}));
  EXPECT_FALSE(r.feasible);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.error.find("NaN"), std::string::npos) << r.error;
  EXPECT_TRUE(std::isinf(r.max_violation));
}

TEST(ProjectionIpopt, ExceptionIsReportedNotThrown) {
  const test::SphereProblem P(3, test::Misbehave::kThrow);
  ProjectionResult r;
  ASSERT_NO_THROW(r = project(P, {0.5, 2.0, -1.0}));
  EXPECT_FALSE(r.feasible);
  EXPECT_NE(r.error.find("test problem throws"), std::string::npos) << r.error;
}

TEST(ProjectionIpopt, InfeasibleProblemIsReported) {
  const test::SphereProblem P(3, test::Misbehave::kInfeasible);
  const auto r = project(P, {0.5, 2.0, -1.0});
  EXPECT_FALSE(r.feasible);
  EXPECT_NE(r.status, 0) << r.status_name();
  EXPECT_GT(r.max_violation, 0.5);
}

TEST(ProjectionIpopt, TimeBudgetStopsTheSolve) {
  const test::SphereProblem P(3, test::Misbehave::kSlow);  // 20 ms an evaluation
  ProjectionOptions opt;
  opt.time_budget_ms = 30;
  const auto r = project(P, {0.5, 2.0, -1.0}, opt);
  EXPECT_FALSE(r.feasible);
  EXPECT_EQ(r.status, 5) << r.status_name();  // User_Requested_Stop
  EXPECT_NE(r.error.find("time budget"), std::string::npos) << r.error;
  EXPECT_LT(r.wall_ms, 10000);  // stopped long before max_iter x 20 ms (a loose bound: a loaded CI machine)
}

TEST(ProjectionIpopt, WrongSeedSizeAndBadOptions) {
  const test::SphereProblem P(3);
  const auto r = project(P, {0.5, 2.0});
  EXPECT_EQ(r.status, kStatusNotRun);
  EXPECT_FALSE(r.feasible);
  ProjectionOptions bad;
  bad.tol = -1;
  EXPECT_THROW(Projector{bad}, Error);
  ProjectionOptions unknown;
  unknown.linear_solver = "no_such_solver";
  // Ipopt validates the string option's value when it is set
  EXPECT_THROW(Projector{unknown}, Error);
}

TEST(ProjectionIpopt, StatusNames) {
  EXPECT_EQ(ipopt_status_name(0), "Solve_Succeeded");
  EXPECT_EQ(ipopt_status_name(-13), "Invalid_Number_Detected");
  EXPECT_EQ(ipopt_status_name(kStatusWorkerCrashed), "Worker_Crashed");
  EXPECT_EQ(ipopt_status_name(12345), "Unknown(12345)");
}

}  // namespace

// The Lagrangian's Hessian by forward differences of J^T lambda: measured worse than L-BFGS on
// Pick-and-Place (docs/solve-format.md) and kept as an option; it must still mostly converge near
// a solution, and its results pass the same independent check.
TEST(ProjectionIpopt, FiniteDifferenceHessianMostlyConverges) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  ProjectionOptions opt;
  opt.hessian = HessianMode::kFiniteDifference;
  Projector proj(opt);
  PhiloxStream rng(31, 0);
  int feasible = 0;
  for (int trial = 0; trial < 6; ++trial) {
    auto seed = hm.x;
    for (auto& v : seed) v += 0.005 * rng.normal();
    const ProjectionResult r = proj.project(P, seed);
    EXPECT_EQ(r.max_violation, check_violation(P, r.x.data()).max_violation());
    EXPECT_TRUE(r.error.empty()) << r.error;
    feasible += r.feasible;
  }
  EXPECT_GE(feasible, 4);
}

// The early stop (ProjectionOptions::stall_*): an infeasible problem whose infeasibility cannot
// shrink is stopped by the rule, well before it would end by itself; a solvable one is not
// touched (bit-identical result); the rule's errors name the field.
TEST(ProjectionIpopt, StallRuleStopsAHopelessSolveOnly) {
  const test::SphereProblem bad(3, test::Misbehave::kInfeasible);
  ProjectionOptions off;
  off.stall_iterations = 0;
  off.time_budget_ms = 0;
  off.max_iter = 300;
  off.record_infeasibility = true;
  const auto r0 = project(bad, {0.5, 2.0, -1.0}, off);
  ASSERT_FALSE(r0.feasible);
  EXPECT_FALSE(r0.stopped_early);
  // one inf_pr per callback: iterations 0 .. last, and a few more around a restoration phase
  EXPECT_GE(int(r0.infeasibility.size()), r0.iterations + 1);
  ProjectionOptions on = off;
  on.stall_iterations = 5;
  on.stall_factor = 0.5;
  on.stall_min_infeasibility = 1e-3;
  const auto r1 = project(bad, {0.5, 2.0, -1.0}, on);
  EXPECT_FALSE(r1.feasible);
  if (r0.iterations > 10) {  // Ipopt ran long enough for the rule to matter
    EXPECT_TRUE(r1.stopped_early) << r1.status_name() << " after " << r1.iterations;
    EXPECT_LT(r1.iterations, r0.iterations);
    EXPECT_EQ(r1.status, 5) << r1.status_name();  // User_Requested_Stop
    EXPECT_EQ(r1.error.rfind("stopped early: infeasibility", 0), 0u) << r1.error;
  }
  // A solvable problem converges exactly as without the rule.
  const test::SphereProblem good(3);
  const auto g0 = project(good, {0.5, 2.0, -1.0}, off), g1 = project(good, {0.5, 2.0, -1.0}, on);
  ASSERT_TRUE(g0.feasible);
  EXPECT_FALSE(g1.stopped_early);
  EXPECT_EQ(g0.x, g1.x);
  EXPECT_EQ(g0.iterations, g1.iterations);
  ProjectionOptions wrong;
  wrong.stall_factor = 0;
  try {
    Projector p{wrong};
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stall_factor"), std::string::npos) << e.what();
  }
}
