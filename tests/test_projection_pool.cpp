// The worker-process pool (pool.h): a stress test (a thousand cheap projections over several
// workers, bit-identical to the serial run), Pick-and-Place seeds likewise, a worker killed by
// SIGSEGV on one seed losing only that seed, the watchdog killing a hanging solve, and the early
// stop after K feasible results.
#include <gtest/gtest.h>

#include <cstring>

#include "dgcs/error.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/projection/pool.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/pick_place_task.h"
#include "fixtures.h"
#include "projection_test_problems.h"

using namespace dgcs;

namespace {

std::vector<std::vector<double>> sphere_seeds(int n, int dim, std::uint64_t seed) {
  std::vector<std::vector<double>> s(size_t(n), std::vector<double>(size_t(dim), 0.0));
  for (int i = 0; i < n; ++i) {
    PhiloxStream rng(seed, std::uint64_t(i));
    for (auto& v : s[size_t(i)]) v = 2 * rng.normal();
  }
  return s;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

void expect_identical(const std::vector<ProjectionResult>& a, const std::vector<ProjectionResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(same_bits(a[i].x, b[i].x)) << "seed " << i;
    EXPECT_EQ(a[i].status, b[i].status) << "seed " << i;
    EXPECT_EQ(a[i].iterations, b[i].iterations) << "seed " << i;
    EXPECT_EQ(a[i].feasible, b[i].feasible) << "seed " << i;
    EXPECT_EQ(a[i].error, b[i].error) << "seed " << i;
  }
}

TEST(ProjectionPool, StressThousandSolvesIdenticalToSerial) {
  const test::SphereProblem P(4);
  const auto seeds = sphere_seeds(1000, 4, 41);
  ProjectionOptions opt;
  opt.time_budget_ms = 0;  // a wall-clock budget would make results depend on the machine's load
  PoolStats serial_stats, pool_stats;
  PoolOptions serial;
  serial.workers = 0;
  const auto a = project_all(P, seeds, opt, serial, &serial_stats);
  PoolOptions four;
  four.workers = 4;
  const auto b = project_all(P, seeds, opt, four, &pool_stats);
  expect_identical(a, b);
  int feasible = 0;
  for (const auto& r : b) feasible += r.feasible;
  EXPECT_GE(feasible, 990);  // nearly every seed reaches the sphere's x0 >= 0.2 cap
  EXPECT_EQ(pool_stats.crashed, 0);
  EXPECT_EQ(pool_stats.workers, 4);
  EXPECT_EQ(pool_stats.workers_started, 4);
  std::printf("[          ] 1000 solves: serial %.0f ms, 4 workers %.0f ms\n", serial_stats.wall_ms, pool_stats.wall_ms);
}

// Thousands of Pick-and-Place projections over 4 workers (on CI's 2 cores): no crash, and every
// result bit-identical to the serial run. Seeds near the hand-made solution, max_iter 30, so
// that the whole test takes tens of seconds.
TEST(ProjectionPool, PickPlaceStressTwoThousandSeedsIdenticalToSerial) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  std::vector<std::vector<double>> seeds;
  PhiloxStream rng(43, 0);
  for (int i = 0; i < 2000; ++i) {
    auto s = hm.x;
    for (auto& v : s) v += 0.01 * rng.normal();
    seeds.push_back(s);
  }
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  opt.max_iter = 30;
  PoolStats st;
  PoolOptions four;
  four.workers = 4;
  const auto a = project_all(P, seeds, 0, opt);
  const auto b = project_all(P, seeds, opt, four, &st);
  expect_identical(a, b);
  int feasible = 0;
  for (const auto& r : b) feasible += r.feasible;
  EXPECT_EQ(st.crashed, 0);
  EXPECT_EQ(st.watchdog_killed, 0);
  EXPECT_GE(feasible, 1000) << "of 2000";
  std::printf("[          ] 2000 pick-place solves: %d feasible, 4 workers %.0f ms\n", feasible, st.wall_ms);
}

TEST(ProjectionPool, SeedsOfSeveralProblemsInOnePoolMatchOneCallPerProblem) {
  // three different problems (pick-place, and spheres in R^4 and R^28), seeds interleaved
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  const test::SphereProblem S1(4), S2(28);
  const std::vector<const Problem*> problems{&S1, &P, &S2};
  const auto pp = rand_seeds(P, 11, 6);
  const auto s1 = sphere_seeds(6, 4, 3), s2 = sphere_seeds(6, 28, 4);
  std::vector<std::vector<double>> seeds;
  std::vector<int> of;
  for (int i = 0; i < 6; ++i) {
    seeds.push_back(s1[size_t(i)]); of.push_back(0);
    seeds.push_back(pp[size_t(i)]); of.push_back(1);
    seeds.push_back(s2[size_t(i)]); of.push_back(2);
  }
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  opt.max_iter = 100;
  PoolOptions pool;
  pool.workers = 3;
  const auto all = project_all(problems, of, seeds, opt, pool);
  const auto a = project_all(S1, s1, 0, opt), b = project_all(P, pp, 0, opt), c = project_all(S2, s2, 0, opt);
  std::vector<ProjectionResult> expected;
  for (int i = 0; i < 6; ++i) {
    expected.push_back(a[size_t(i)]);
    expected.push_back(b[size_t(i)]);
    expected.push_back(c[size_t(i)]);
  }
  expect_identical(all, expected);
  // mismatched indices are refused, naming the seed
  of[4] = 3;
  try {
    project_all(problems, of, seeds, opt, pool);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("seed 4 names problem 3 of 3"), std::string::npos) << e.what();
  }
  of.pop_back();
  EXPECT_THROW(project_all(problems, of, seeds, opt, pool), Error);
}

TEST(ProjectionPool, PickPlaceRandSeedsIdenticalToSerial) {
  const auto hm = test::hand_made_pick_place();
  const PickPlaceProblem P(hm.scene);
  const auto seeds = rand_seeds(P, 5, 16);
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  opt.max_iter = 100;
  const auto a = project_all(P, seeds, 0, opt);
  const auto b = project_all(P, seeds, 2, opt);
  expect_identical(a, b);
  int feasible = 0;
  for (const auto& r : b) {
    feasible += r.feasible;
    if (r.feasible) { EXPECT_LE(check_violation(P, r.x.data()).max_violation(), kFeasibilityTolerance); }
  }
  std::printf("[          ] hand-made scene, 16 Rand seeds: %d feasible\n", feasible);
  EXPECT_GT(feasible, 0);
}

TEST(ProjectionPool, CrashLosesOnlyItsSeed) {
  const test::SphereProblem P(3, test::Misbehave::kSegvOnMagic);
  auto seeds = sphere_seeds(60, 3, 42);
  seeds[17][0] = test::SphereProblem::kMagic;
  seeds[40][0] = test::SphereProblem::kMagic;
  PoolStats stats;
  PoolOptions po;
  po.workers = 3;
  const auto r = project_all(P, seeds, ProjectionOptions{}, po, &stats);
  ASSERT_EQ(r.size(), seeds.size());
  EXPECT_EQ(stats.crashed, 2);
  EXPECT_EQ(stats.workers_started, 5);  // 3 + 2 replacements
  for (size_t i = 0; i < r.size(); ++i) {
    if (i == 17 || i == 40) {
      EXPECT_EQ(r[i].status, kStatusWorkerCrashed);
      EXPECT_FALSE(r[i].feasible);
      EXPECT_NE(r[i].error.find("signal 11"), std::string::npos) << r[i].error;
      EXPECT_EQ(r[i].x, seeds[i]);
    } else {
      EXPECT_TRUE(r[i].feasible) << i << ": " << r[i].status_name() << " " << r[i].error;
    }
  }
}

TEST(ProjectionPool, WatchdogKillsAHangingSolve) {
  const test::SphereProblem P(3, test::Misbehave::kHangOnMagic);
  auto seeds = sphere_seeds(12, 3, 43);
  seeds[5][0] = test::SphereProblem::kMagic;
  ProjectionOptions opt;
  opt.time_budget_ms = 2000;  // the hang is inside an evaluation: Ipopt's own checks never run
  PoolOptions po;
  po.workers = 2;
  po.watchdog_ms = 400;
  PoolStats stats;
  const auto r = project_all(P, seeds, opt, po, &stats);
  EXPECT_EQ(stats.watchdog_killed, 1);
  EXPECT_EQ(r[5].status, kStatusWatchdogKilled);
  EXPECT_NE(r[5].error.find("watchdog"), std::string::npos);
  for (size_t i = 0; i < r.size(); ++i)
    if (i != 5) { EXPECT_TRUE(r[i].feasible) << i; }
  EXPECT_LT(stats.wall_ms, 50000);  // the hanging solve sleeps far longer (loose: a loaded CI machine)
}

TEST(ProjectionPool, EmptyAndSingleSeed) {
  const test::SphereProblem P(3);
  EXPECT_TRUE(project_all(P, {}, 4, ProjectionOptions{}).empty());
  const auto r = project_all(P, {{0.5, 1.0, 1.0}}, 4, ProjectionOptions{});
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(r[0].feasible);
}

TEST(ProjectionPool, FailuresInWorkersAreResults) {
  const test::SphereProblem P(3, test::Misbehave::kNaN);
  const auto r = project_all(P, sphere_seeds(6, 3, 44), 2, ProjectionOptions{});
  for (const auto& x : r) {
    EXPECT_FALSE(x.feasible);
    EXPECT_NE(x.error.find("NaN"), std::string::npos) << x.error;
  }
}

// stop_after_feasible: the call returns once K feasible results are in; a worker busy with a
// hanging solve is killed, not waited for; every unfinished seed is cancelled; first_feasible_ms
// times the first feasible result from the call's start.
TEST(ProjectionPool, StopAfterFeasibleCancelsTheRestAndKillsBusyWorkers) {
  const test::SphereProblem P(3, test::Misbehave::kHangOnMagic);
  auto seeds = sphere_seeds(40, 3, 45);
  seeds[0][0] = test::SphereProblem::kMagic;  // worker 1 hangs on it (30 s) until the pool kills it
  ProjectionOptions opt;
  opt.time_budget_ms = 0;
  PoolOptions po;
  po.workers = 2;
  po.watchdog_ms = -1;  // only the early stop can end the hanging solve
  po.stop_after_feasible = 3;
  PoolStats stats;
  const auto r = project_all(P, seeds, opt, po, &stats);
  ASSERT_EQ(r.size(), seeds.size());
  EXPECT_EQ(r[0].status, kStatusCancelled);
  EXPECT_NE(r[0].error.find("cancelled"), std::string::npos) << r[0].error;
  int feasible = 0, cancelled = 0;
  for (const auto& x : r) {
    feasible += x.feasible;
    if (x.status == kStatusCancelled) {
      ++cancelled;
      EXPECT_FALSE(x.feasible);
    }
  }
  EXPECT_GE(feasible, 3);
  EXPECT_LE(feasible, 3 + po.workers - 1);  // results of one poll round are all kept
  EXPECT_EQ(cancelled, stats.cancelled);
  EXPECT_EQ(feasible + cancelled, int(seeds.size()));  // the sphere's other seeds all project feasibly
  EXPECT_GT(stats.first_feasible_ms, 0);
  EXPECT_LE(stats.first_feasible_ms, stats.wall_ms);
  EXPECT_LT(stats.wall_ms, 20000);  // the hanging solve would take 30 s (loose: a loaded CI machine)

  // in this process (workers 0): exactly the first K seeds that project feasibly, the rest cancelled
  const test::SphereProblem Q(3);
  PoolOptions serial;
  serial.workers = 0;
  serial.stop_after_feasible = 2;
  PoolStats s2;
  const auto q = project_all(Q, sphere_seeds(10, 3, 46), opt, serial, &s2);
  int k = 0;
  for (const auto& x : q) {
    if (k < 2) {
      EXPECT_NE(x.status, kStatusCancelled);
      k += x.feasible;
    } else {
      EXPECT_EQ(x.status, kStatusCancelled);
    }
  }
  EXPECT_EQ(k, 2);
  EXPECT_GT(s2.first_feasible_ms, 0);

  // no feasible result: nothing cancelled, no first time; a negative count is refused
  const test::SphereProblem none(3, test::Misbehave::kInfeasible);
  PoolStats s3;
  const auto n = project_all(none, sphere_seeds(4, 3, 47), opt, po, &s3);
  for (const auto& x : n) EXPECT_NE(x.status, kStatusCancelled);
  EXPECT_EQ(s3.first_feasible_ms, -1);
  EXPECT_EQ(s3.cancelled, 0);
  po.stop_after_feasible = -1;
  EXPECT_THROW(project_all(Q, sphere_seeds(2, 3, 48), opt, po), Error);
}

}  // namespace
