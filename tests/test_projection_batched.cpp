// The batched projector (core/projection/include/dgcs/projection/batched_projector.h, run on
// CPU threads by batched.h): on fixed Rand seeds of every task it certifies a stated fraction,
// every result it calls feasible passes the independent check again, the zero-iteration control
// certifies nothing; float + double polish; the hybrid's paths; errors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/batched_projector.h"
#include "dgcs/projection/seeders.h"
#include "dgcs/scenes/task.h"
#include "projection_test_problems.h"

namespace dgcs {
namespace {

struct Fixed {
  std::unique_ptr<Problem> problem;
  std::vector<std::vector<double>> seeds;
};

// Easy-preset scene 1 of a task (no solvability check to draw it), 16 Rand seeds.
Fixed fixed_set(const std::string& task, int n = 16) {
  const TaskSpec& t = task_spec(task);
  Fixed f;
  f.problem = t.make_problem(t.sample_scene(1, Difficulty::kEasy));
  f.seeds = rand_seeds(*f.problem, t.reference_point(*f.problem), 0, n);
  return f;
}

int certified(const Problem& p, const std::vector<ProjectionResult>& res) {
  int k = 0;
  for (const auto& r : res) {
    const double v = check_violation(p, r.x.data()).max_violation();
    EXPECT_EQ(r.feasible, v <= kFeasibilityTolerance) << r.status_name() << " " << v;
    EXPECT_DOUBLE_EQ(r.max_violation, v);
    k += r.feasible;
  }
  return k;
}

// Minimum certified counts of 16 seeds (measured 16 / 8 / 13 in double, 16 / 9 / 13 in float on
// the 2-core dev machine; each minimum 2 below, for other machines' rounding; docs/solve-format.md).
struct Expect {
  const char* task;
  int min_double, min_float;
};

class BatchedPerTask : public ::testing::TestWithParam<Expect> {};

TEST_P(BatchedPerTask, CertifiesAStatedFractionAndTheControlNothing) {
  const Expect e = GetParam();
  const Fixed f = fixed_set(e.task);
  BatchedOptions o;
  o.threads = 2;
  const auto res = project_batched(*f.problem, f.seeds, o);
  ASSERT_EQ(res.size(), f.seeds.size());
  const int ok = certified(*f.problem, res);
  EXPECT_GE(ok, e.min_double) << e.task;
  for (const auto& r : res) {
    if (r.feasible) {
      EXPECT_EQ(r.status, kStatusBatchedConverged) << r.status_name();
    }
  }
  // Same seeds, same results whatever the thread count.
  o.threads = 1;
  const auto res1 = project_batched(*f.problem, f.seeds, o);
  for (size_t i = 0; i < res.size(); ++i) EXPECT_EQ(res[i].x, res1[i].x) << "seed " << i;
  // Control: no iterations, nothing certified (Rand seeds are not solutions).
  o.max_iter = 0;
  EXPECT_EQ(certified(*f.problem, project_batched(*f.problem, f.seeds, o)), 0) << e.task;
  // float, then the double polish.
  BatchedOptions fl;
  fl.threads = 2;
  fl.precision = "float";
  EXPECT_GE(certified(*f.problem, project_batched(*f.problem, f.seeds, fl)), e.min_float) << e.task;
}

INSTANTIATE_TEST_SUITE_P(Tasks, BatchedPerTask,
                         ::testing::Values(Expect{"pick-place", 14, 14}, Expect{"handover", 6, 6},
                                           Expect{"assembly", 11, 11}),
                         [](const auto& info) {
                           std::string s = info.param.task;
                           for (auto& c : s) if (c == '-') c = '_';
                           return s;
                         });

TEST(ProjectionBatched, HybridPathsAndEveryResultChecked) {
  const Fixed f = fixed_set("pick-place", 8);
  HybridOptions o;
  o.batched.threads = 2;
  o.pool.workers = 2;
  o.ipopt.time_budget_ms = 0;
  std::vector<ProjectionPath> paths;
  const auto res = project_hybrid(*f.problem, f.seeds, o, &paths);
  ASSERT_EQ(paths.size(), res.size());
  const auto alone = project_batched(*f.problem, f.seeds, o.batched);
  certified(*f.problem, res);
  for (size_t i = 0; i < res.size(); ++i) {
    EXPECT_EQ(paths[i] == ProjectionPath::kBatched, alone[i].feasible) << "seed " << i;
    if (paths[i] == ProjectionPath::kBatched) EXPECT_EQ(res[i].x, alone[i].x);
    else EXPECT_EQ(paths[i] == ProjectionPath::kBatchedIpopt, alone[i].max_violation <= o.warm_start_violation);
  }
  EXPECT_STREQ(projection_path_name(ProjectionPath::kBatchedIpopt), "batched+ipopt");
}

// The hybrid's second half reports its pool's stats: two seeds whose solve kills its worker count
// as crashed (the dataset's stats.json adds them up), the others are Ipopt's results.
TEST(ProjectionBatched, HybridReportsThePoolsCrashes) {
  const test::SphereProblem P(3, test::Misbehave::kSegvOnMagic);
  std::vector<std::vector<double>> seeds(12, std::vector<double>{0.3, -0.2, 0.1});
  for (size_t i = 0; i < seeds.size(); ++i) seeds[i][1] += 0.05 * double(i);
  seeds[3][0] = test::SphereProblem::kMagic;
  seeds[8][0] = test::SphereProblem::kMagic;
  std::vector<ProjectionResult> first(seeds.size());
  for (size_t i = 0; i < seeds.size(); ++i) {  // none certified, all far: every seed goes to Ipopt
    first[i].x = seeds[i];
    first[i].max_violation = 1.0;
  }
  HybridOptions o;
  o.pool.workers = 2;
  o.ipopt.time_budget_ms = 0;
  PoolStats stats;
  stats.crashed = 99;  // overwritten
  std::vector<ProjectionPath> paths;
  const auto res = project_hybrid_from(P, seeds, first, o, &paths, &stats);
  ASSERT_EQ(res.size(), seeds.size());
  EXPECT_EQ(stats.crashed, 2);
  EXPECT_EQ(stats.workers, 2);
  EXPECT_GT(stats.first_feasible_ms, 0);  // none certified by the first half: the pool's time
  for (size_t i = 0; i < res.size(); ++i) {
    EXPECT_EQ(paths[i], ProjectionPath::kIpopt);
    EXPECT_EQ(res[i].status == kStatusWorkerCrashed, i == 3 || i == 8) << i;
    if (i != 3 && i != 8) {
      EXPECT_TRUE(res[i].feasible) << i;
    }
  }
  // all certified by the first half: no pool, zero stats
  for (auto& r : first) r.feasible = true;
  project_hybrid_from(P, seeds, first, o, nullptr, &stats);
  EXPECT_EQ(stats.crashed, 0);
  EXPECT_EQ(stats.workers, 0);
}

// pool.stop_after_feasible K (`--projector auto --stop-after K`): the batched half certified C; C >= K:
// the pool does not run, the uncertified seeds are cancelled (the seed as x, path kCancelled); C < K:
// the pool runs on the uncertified ones and stops once K - C of them are feasible.
TEST(ProjectionBatched, HybridStopAfterSkipsOrStopsThePool) {
  const test::SphereProblem P(3, test::Misbehave::kSegvOnMagic);
  std::vector<std::vector<double>> seeds(10, std::vector<double>{0.3, -0.2, 0.1});
  for (size_t i = 0; i < seeds.size(); ++i) seeds[i][1] += 0.05 * double(i);
  std::vector<ProjectionResult> first(seeds.size());
  for (size_t i = 0; i < seeds.size(); ++i) {
    first[i].x = seeds[i];
    first[i].max_violation = 1.0;
  }
  first[4].feasible = true;  // the batched half certified seed 4 and seed 7 only
  first[4].max_violation = 0;
  first[7].feasible = true;
  first[7].max_violation = 0;
  HybridOptions o;
  o.pool.workers = 0;  // in this process, serial: which seeds the pool finishes first is known
  o.ipopt.time_budget_ms = 0;
  std::vector<ProjectionPath> paths;
  PoolStats stats;
  for (int k : {1, 2}) {
    o.pool.stop_after_feasible = k;
    const auto res = project_hybrid_from(P, seeds, first, o, &paths, &stats);
    EXPECT_EQ(stats.cancelled, 8) << "K " << k;
    EXPECT_EQ(stats.workers, 0) << "K " << k;
    EXPECT_EQ(stats.first_feasible_ms, 0) << "K " << k;  // the batched results held one at the start
    for (size_t i = 0; i < res.size(); ++i) {
      const bool certified = i == 4 || i == 7;
      EXPECT_EQ(res[i].feasible, certified) << "K " << k << " seed " << i;
      EXPECT_EQ(paths[i], certified ? ProjectionPath::kBatched : ProjectionPath::kCancelled) << "K " << k << " seed " << i;
      if (!certified) {
        EXPECT_EQ(res[i].status, kStatusCancelled) << i;
        EXPECT_EQ(res[i].x, seeds[i]) << i;
      }
    }
  }
  EXPECT_STREQ(projection_path_name(ProjectionPath::kCancelled), "cancelled");
  // K 3: one more needed; the serial pool solves seed 0 (feasible: a sphere projection), the rest cancelled
  o.pool.stop_after_feasible = 3;
  const auto res = project_hybrid_from(P, seeds, first, o, &paths, &stats);
  int feasible = 0;
  for (const auto& r : res) feasible += r.feasible ? 1 : 0;
  EXPECT_EQ(feasible, 3);
  EXPECT_TRUE(res[0].feasible);
  EXPECT_EQ(paths[0], ProjectionPath::kIpopt);
  EXPECT_EQ(stats.cancelled, 7);
  for (size_t i = 1; i < res.size(); ++i)
    if (i != 4 && i != 7) {
      EXPECT_EQ(paths[i], ProjectionPath::kCancelled) << i;
    }
  // K 0: every uncertified seed is projected
  o.pool.stop_after_feasible = 0;
  const auto all = project_hybrid_from(P, seeds, first, o, &paths, &stats);
  for (size_t i = 0; i < all.size(); ++i) EXPECT_TRUE(all[i].feasible) << i;
  EXPECT_EQ(stats.cancelled, 0);
  EXPECT_EQ(stats.first_feasible_ms, 0);
}

// A toy task for the template itself: variables a (2 numbers), b (1); E: |a|^2 - 1 = 0;
// I: x0_min - a0 <= 0; E (couple): b - a0 = 0. Its exact projections are known.
struct ToyEval {
  using Vars = blocks::VarSizes<2, 1>;
  template <class T>
  struct Params {
    T x0_min;
    int couple;
  };
  template <class T, class Sink>
  static void evaluate(const Params<T>& p, const T* x, Sink& sink) {
    T* J;
    T* f = sink.begin(0, 0, 1, 1, J);
    f[0] = x[0] * x[0] + x[1] * x[1] - 1;
    if (J) { J[0] = 2 * x[0]; J[1] = 2 * x[1]; }
    f = sink.begin(1, 0, 1, 1, J);
    f[0] = p.x0_min - x[0];
    if (J) J[0] = -1;
    if (p.couple) {
      f = sink.begin(2, 0, 1, 3, J);
      f[0] = x[2] - x[0];
      if (J) { J[0] = -1; J[2] = 1; }
    }
  }
};

template <class T>
std::vector<T> toy_project(T x0_min, int couple, std::vector<T> seed, std::vector<T> lower, std::vector<T> upper,
                           int* status, T tol) {
  const int n = 3, m = couple ? 3 : 2, nb = m, nnz = couple ? 7 : 4;
  const unsigned char ineq[3] = {0, 1, 0};
  batched::Layout<T> L{n, m, nnz, nb, ineq, lower.data(), upper.data()};
  batched::Settings<T> S;
  S.tol = tol;
  if (std::is_same<T, float>::value) S.mu_min = T(1e-6);
  std::vector<T> reals(size_t(batched::work_reals(n, m, nnz, S.stall_iterations)));
  std::vector<int> ints(size_t(batched::work_ints(n, nb)));
  std::vector<unsigned char> flags(static_cast<size_t>(m));
  std::vector<T> x(3);
  int it = 0;
  T viol = 0;
  *status = batched::project_one<ToyEval, T>({x0_min, couple}, L, seed.data(), x.data(), S, {reals.data(), ints.data(), flags.data()},
                                             &it, &viol);
  return x;
}

template <class T>
void toy_cases(T tol, double eps) {
  const T inf = T(1e9);
  int st = -1;
  // Onto the circle: the radial projection of (2, 1).
  auto x = toy_project<T>(T(-10), 0, {2, 1, T(0.3)}, {-inf, -inf, -inf}, {inf, inf, inf}, &st, tol);
  EXPECT_EQ(st, batched::kConverged);
  EXPECT_NEAR(x[0], 2 / std::sqrt(5.0), eps);
  EXPECT_NEAR(x[1], 1 / std::sqrt(5.0), eps);
  EXPECT_NEAR(x[2], 0.3, eps);  // untouched by any row
  // The inequality a0 >= 0.8 cuts it: (0.1, 1) goes to (0.8, 0.6), the row pushed ineq_target
  // (1e-8) inside.
  x = toy_project<T>(T(0.8), 0, {T(0.1), 1, 0}, {-inf, -inf, -inf}, {inf, inf, inf}, &st, tol);
  EXPECT_EQ(st, batched::kConverged);
  const double a0 = 0.8 + 1e-8;
  EXPECT_NEAR(x[0], a0, eps);
  EXPECT_NEAR(x[1], std::sqrt(1 - a0 * a0), eps);
  // A bound a0 <= 0.5 holds the step: (2, 0.1) goes to (0.5, sqrt(0.75)).
  x = toy_project<T>(T(-10), 0, {2, T(0.1), 0}, {-inf, -inf, -inf}, {T(0.5), inf, inf}, &st, tol);
  EXPECT_EQ(st, batched::kConverged);
  EXPECT_NEAR(x[0], 0.5, eps);
  EXPECT_NEAR(x[1], std::sqrt(0.75), eps);
  // A coupled row over both variables (block columns a0 a1 b): b follows a0.
  x = toy_project<T>(T(-10), 1, {0, 2, T(0.7)}, {-inf, -inf, -inf}, {inf, inf, inf}, &st, tol);
  EXPECT_EQ(st, batched::kConverged);
  EXPECT_NEAR(x[2], x[0], eps);
  EXPECT_NEAR(x[0] * x[0] + x[1] * x[1], 1, eps);
  // Infeasible: a0 >= 2 and the unit circle; stalls (early exit), never converges.
  x = toy_project<T>(T(2), 0, {T(0.1), 1, 0}, {-inf, -inf, -inf}, {inf, inf, inf}, &st, tol);
  EXPECT_NE(st, batched::kConverged);
}

TEST(ProjectionBatched, TemplateOnAToyTaskDouble) { toy_cases<double>(1e-12, 1e-9); }
TEST(ProjectionBatched, TemplateOnAToyTaskFloat) { toy_cases<float>(1e-5f, 1e-4); }

TEST(ProjectionBatched, ErrorsNameWhatIsWrong) {
  const test::SphereProblem sphere(3);
  try {
    project_batched(sphere, {{0.1, 0.2, 0.3}});
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not supported"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(batched_supports(sphere));
  const Fixed f = fixed_set("assembly", 1);
  EXPECT_TRUE(batched_supports(*f.problem));
  try {
    project_batched(*f.problem, {f.seeds[0], {1.0, 2.0}});
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("seed 1 has 2 values"), std::string::npos) << e.what();
  }
  BatchedOptions bad;
  bad.precision = "half";
  EXPECT_THROW(project_batched(*f.problem, f.seeds, bad), Error);
  BatchedOptions negative_stop;
  negative_stop.stop_after_converged = -1;
  try {
    project_batched(*f.problem, f.seeds, negative_stop);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stop_after_converged"), std::string::npos) << e.what();
  }
  for (const int w : {-1, 3, 16}) {
    BatchedOptions bad_warps;
    bad_warps.gpu_warps_per_problem = w;
    try {
      project_batched(*f.problem, f.seeds, bad_warps);
      ADD_FAILURE() << "no throw for gpu_warps_per_problem " << w;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("gpu_warps_per_problem"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(ipopt_status_name(kStatusBatchedStalled), "Batched_Stalled");
  EXPECT_EQ(ipopt_status_name(kStatusBatchedCancelled), "Batched_Cancelled");
}

}  // namespace
}  // namespace dgcs
