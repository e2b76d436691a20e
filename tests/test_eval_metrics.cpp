// The paper's metrics (dgcs/eval/sample_metrics.h, dgcs/dataset/evaluation.h) against hand
// computations, and the factored analytic term's block split (factor_block_weight).
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "dgcs/dataset/evaluation.h"
#include "dgcs/eval/sample_metrics.h"
#include "dgcs/nn/factored_model.h"
#include "dgcs/scenes/pick_place_example.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

using dgcs::VariableInfo;
namespace ev = dgcs::eval;
constexpr double kPi = 3.14159265358979323846;

TEST(EvalMetrics, RotationAngleIsSignFreeAndExact) {
  const double id[4] = {1, 0, 0, 0};
  const double z90[4] = {std::cos(kPi / 4), 0, 0, std::sin(kPi / 4)};
  const double z90neg[4] = {-z90[0], 0, 0, -z90[3]};
  EXPECT_NEAR(ev::rotation_angle(id, z90), kPi / 2, 1e-12);
  EXPECT_NEAR(ev::rotation_angle(id, z90neg), kPi / 2, 1e-12);  // -q is the same rotation
  const double tiny[4] = {std::cos(0.5e-7), std::sin(0.5e-7), 0, 0};  // 1e-7 rad about x
  EXPECT_NEAR(ev::rotation_angle(id, tiny), 1e-7, 1e-13);
  const double flip[4] = {0, 1, 0, 0};
  EXPECT_NEAR(ev::rotation_angle(id, flip), kPi, 1e-12);
  const double zero[4] = {0, 0, 0, 0};
  EXPECT_THROW(ev::rotation_angle(id, zero), dgcs::Error);
  EXPECT_NEAR(ev::wrap_angle(3.1 - (-3.1)), 6.2 - 2 * kPi, 1e-12);
}

// d over a pose (7), joints (2) and a base (3), term by term.
TEST(EvalMetrics, DistanceIsTheDocumentedSum) {
  const std::vector<VariableInfo> vars = {{"a", "pose_wxyz", "", 0, 7}, {"j", "joints", "", 7, 2}, {"b", "base_se2", "", 9, 3}};
  const double c = std::cos(kPi / 4), s = std::sin(kPi / 4);
  const std::vector<double> x = {0, 0, 0, 1, 0, 0, 0, 0.5, -0.2, 1, 2, 3.1};
  const std::vector<double> y = {0.03, 0.04, 0, c, 0, 0, s, 0.6, -0.2, 1, 2, -3.1};
  const double w = 0.01 * 180 / kPi;  // 0.5730 m per rad: 1 degree = 1 cm
  const double want = std::sqrt(0.05 * 0.05 + (w * kPi / 2) * (w * kPi / 2) + (w * 0.1) * (w * 0.1) +
                                (w * (2 * kPi - 6.2)) * (w * (2 * kPi - 6.2)));
  EXPECT_NEAR(ev::solution_distance(vars, x.data(), y.data()), want, 1e-12);
  EXPECT_NEAR(ev::solution_distance(vars, y.data(), x.data()), want, 1e-12);
  EXPECT_EQ(ev::solution_distance(vars, x.data(), x.data()), 0.0);
  ev::DistanceWeights only_pos;
  only_pos.rotation = only_pos.joint = 0;
  EXPECT_NEAR(ev::solution_distance(vars, x.data(), y.data(), only_pos), 0.05, 1e-12);
  const std::vector<VariableInfo> bad = {{"a", "pose_wxyz", "", 0, 6}};
  EXPECT_THROW(ev::solution_distance(bad, x.data(), y.data()), dgcs::Error);
}

// S = {0, 1, 10}, R = {0.5, 9} on one value: precision (0.5 + 0.5 + 1) / 3, coverage (0.5 + 1) / 2.
TEST(EvalMetrics, PrecisionCoverageAndModesByHand) {
  const std::vector<VariableInfo> v = {{"x", "vector", "", 0, 1}};
  const std::vector<double> S = {0, 1, 10}, R = {0.5, 9};
  EXPECT_NEAR(ev::mean_nearest_distance(v, 1, S, R), 2.0 / 3.0, 1e-15);
  EXPECT_NEAR(ev::mean_nearest_distance(v, 1, R, S), 0.75, 1e-15);
  EXPECT_NEAR(ev::mean_nearest_other(v, 1, {0, 1, 3}), 4.0 / 3.0, 1e-15);
  EXPECT_TRUE(std::isnan(ev::mean_nearest_distance(v, 1, {}, R)));
  EXPECT_TRUE(std::isnan(ev::mean_nearest_other(v, 1, {2})));
  EXPECT_NEAR(ev::mode_coverage({1, 1, 3, 7}, {1, 2, 3, 3}), 2.0 / 3.0, 1e-15);
  EXPECT_EQ(ev::mode_coverage({}, {4}), 0.0);
  EXPECT_TRUE(std::isnan(ev::mode_coverage({1}, {})));
}

// Sets large enough that the nearest-neighbour means run on threads: the same bits as the serial
// loop over rows (each row's minimum found by one thread, the rows summed in order).
TEST(EvalMetrics, ThreadedNearestMeansEqualTheSerialLoop) {
  const std::vector<VariableInfo> v = {{"p", "pose_wxyz", "", 0, 7}, {"q", "joints", "", 7, 3}};
  const int dim = 10;
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  };
  auto rows = [&](int n) {
    std::vector<double> x(std::size_t(n) * dim);
    for (double& e : x) e = uniform();
    return x;
  };
  const std::vector<double> from = rows(700), to = rows(600);
  auto serial = [&](const std::vector<double>& a, const std::vector<double>& b, bool skip_self) {
    double sum = 0;
    const std::size_t na = a.size() / dim, nb = b.size() / dim;
    for (std::size_t i = 0; i < na; ++i) {
      double best = INFINITY;
      for (std::size_t j = 0; j < nb; ++j)
        if (!skip_self || i != j) best = std::min(best, ev::solution_distance(v, &a[i * dim], &b[j * dim]));
      sum += best;
    }
    return sum / double(na);
  };
  for (int threads : {0, 1, 2, 3, 7}) {  // 0: one per online CPU
    EXPECT_EQ(ev::mean_nearest_distance(v, dim, from, to, {}, threads), serial(from, to, false)) << threads;
    EXPECT_EQ(ev::mean_nearest_distance(v, dim, to, from, {}, threads), serial(to, from, false)) << threads;
    EXPECT_EQ(ev::mean_nearest_other(v, dim, from, {}, threads), serial(from, from, true)) << threads;
  }
}

// evaluate_seeder on the hand-made Pick-and-Place example (its exact solution the one reference):
// a seeder returning the reference scores 0 everywhere and projects feasible; one shifting p by
// 3 cm along x scores precision = coverage = 0.03 exactly.
TEST(EvalMetrics, EvaluateSeederOnTheExample) {
  const dgcs::PickPlaceExample ex = dgcs::make_pick_place_example();
  dgcs::SplitData test;
  test.task = "pick-place";
  test.scenes = {ex.scene};
  test.tau = dgcs::render_tau(ex.scene).data;
  test.x = ex.x;
  test.instance = {0};
  test.x_dim = int(ex.x.size());
  const dgcs::TaskSpec& task = dgcs::task_spec("pick-place");
  dgcs::EvaluationOptions o;
  o.samples = 3;
  o.workers = 0;
  o.test_instances = 5;
  auto shifted = [&](double dx) {
    return [&, dx](const dgcs::Problem&, const float*, int n, std::uint64_t, std::vector<double>& x) {
      x.clear();
      for (int i = 0; i < n; ++i) {
        std::vector<double> r = ex.x;
        r[0] += dx;
        x.insert(x.end(), r.begin(), r.end());
      }
    };
  };
  const dgcs::EvaluationTable same = dgcs::evaluate_seeder(task, test, shifted(0.0), o);
  ASSERT_EQ(same.instances.size(), 1u);
  EXPECT_LT(same.mean.error, 1e-10);
  EXPECT_EQ(same.mean.seed_precision, 0.0);
  EXPECT_EQ(same.mean.seed_coverage, 0.0);
  EXPECT_EQ(same.mean.success_rate, 1.0);
  EXPECT_NEAR(same.mean.solution_precision, 0.0, 1e-6);
  EXPECT_EQ(same.mean.mode_coverage, 1.0);
  EXPECT_EQ(same.mean.reference_modes, 1);
  EXPECT_TRUE(std::isnan(same.mean.reference_scale));  // one reference: no nearest other
  // the batched projector and the hybrid project the exact solution feasible too; a shifted seed
  // comes back feasible near the reference (the projection pulls it onto the manifold)
  for (const std::string projector : {"batched", "hybrid"}) {
    o.projector = projector;
    const dgcs::EvaluationTable b = dgcs::evaluate_seeder(task, test, shifted(0.0), o);
    EXPECT_EQ(b.mean.success_rate, 1.0) << projector;
    EXPECT_NEAR(b.mean.solution_precision, 0.0, 1e-6) << projector;
    EXPECT_EQ(b.mean.mode_coverage, 1.0) << projector;
    const dgcs::EvaluationTable s = dgcs::evaluate_seeder(task, test, shifted(0.01), o);
    EXPECT_EQ(s.mean.feasible, 3) << projector;
    EXPECT_LT(s.mean.solution_precision, s.mean.seed_precision) << projector;
  }
  o.projector = "simplex";
  EXPECT_THROW(dgcs::evaluate_seeder(task, test, shifted(0.0), o), dgcs::Error);
  o.projector = "ipopt";
  o.project = false;
  const dgcs::EvaluationTable off = dgcs::evaluate_seeder(task, test, shifted(0.03), o);
  EXPECT_NEAR(off.mean.seed_precision, 0.03, 1e-12);
  EXPECT_NEAR(off.mean.seed_coverage, 0.03, 1e-12);
  EXPECT_GT(off.mean.error, 1e-6);  // off the manifold
  EXPECT_TRUE(std::isnan(off.mean.success_rate));
  // a seeder giving the wrong number of values is refused
  auto bad = [&](const dgcs::Problem&, const float*, int, std::uint64_t, std::vector<double>& x) { x.assign(5, 0.0); };
  EXPECT_THROW(dgcs::evaluate_seeder(task, test, bad, o), dgcs::Error);
}

// Every block of every task belongs to exactly one factor (weight 1 there, 0 elsewhere): the one
// of its last-sampled variable, whose parents hold the block's other variables.
TEST(EvalMetrics, EveryBlockHasExactlyOneFactor) {
  for (const std::string name : {"pick-place", "handover", "assembly"}) {
    const dgcs::TaskSpec& task = dgcs::task_spec(name);
    const auto problem = task.make_problem(task.sample_scene(11, dgcs::Difficulty::kEasy));
    const auto& order = problem->sampling_order();
    std::vector<std::function<double(const dgcs::BlockInfo&)>> w;
    for (const auto& f : order) w.push_back(dgcs::nn::factor_block_weight(problem->variables(), order, f.variable));
    for (const dgcs::BlockInfo& b : problem->blocks()) {
      double sum = 0;
      for (std::size_t k = 0; k < order.size(); ++k) {
        sum += w[k](b);
        if (w[k](b) == 1.0) {
          std::set<std::string> allowed(order[k].parents.begin(), order[k].parents.end());
          allowed.insert(order[k].variable);
          for (int v : b.vars) EXPECT_TRUE(allowed.count(problem->variables()[std::size_t(v)].name)) << name << " " << b.name;
        }
      }
      EXPECT_EQ(sum, 1.0) << name << " " << b.name;
    }
    EXPECT_THROW(dgcs::nn::factor_block_weight(problem->variables(), order, "no_such"), dgcs::Error);
  }
}

}  // namespace
