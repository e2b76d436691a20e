// The data side of the model: quaternion signs made canonical (w >= 0) when a dataset is loaded,
// and the held-out metric (docs/nn.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/handover_sampler.h"
#include "dgcs/scenes/pick_place_example.h"

namespace {

using namespace dgcs::nn;

std::vector<dgcs::VariableInfo> two_poses_and_joints() {
  return {{"p", "pose_wxyz", "", 0, 7}, {"t", "pose_wxyz", "", 7, 7}, {"q", "joints", "", 14, 3}};
}

TEST(NnData, QuaternionsAreMadeWNonNegative) {
  const auto vars = two_poses_and_joints();
  // rows: (p quaternion, t quaternion); joints -1, -2, -3 must never change
  const std::vector<std::vector<float>> quats = {
      {0.5f, -0.5f, 0.5f, -0.5f, -0.6f, 0.f, 0.8f, 0.f},  // t flipped
      {-1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f},          // p flipped
      {0.f, -0.6f, 0.8f, 0.f, 0.f, 0.f, 0.f, -1.f},       // w = 0: first non-zero made positive: both flipped
      {0.f, 0.f, 0.6f, 0.8f, -0.f, 0.f, 0.f, 0.f}};       // already canonical (-0 counts as 0; zero vector unchanged)
  Tensor x({4, 17});
  for (int i = 0; i < 4; ++i) {
    float* r = x.data() + 17 * i;
    for (int k = 0; k < 3; ++k) r[k] = float(i + k), r[7 + k] = float(-i - k);
    for (int k = 0; k < 4; ++k) r[3 + k] = quats[i][k], r[10 + k] = quats[i][4 + k];
    for (int k = 0; k < 3; ++k) r[14 + k] = float(-1 - k);
  }
  const Tensor before = x;
  EXPECT_EQ(canonicalize_quaternions(x, vars), 4);
  const int flipped[4][2] = {{0, 1}, {1, 0}, {1, 1}, {0, 0}};
  for (int i = 0; i < 4; ++i) {
    const float* r = x.data() + 17 * i;
    const float* b = before.data() + 17 * i;
    for (int v = 0; v < 2; ++v) {
      const int q = 3 + 7 * v;
      for (int k = 0; k < 4; ++k) EXPECT_EQ(r[q + k], flipped[i][v] ? -b[q + k] : b[q + k]) << "row " << i << " pose " << v;
      EXPECT_GE(r[q], 0.f);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(r[7 * v + k], b[7 * v + k]) << "positions untouched";
    }
    for (int k = 14; k < 17; ++k) EXPECT_EQ(r[k], b[k]) << "joints untouched";
  }
  EXPECT_EQ(canonicalize_quaternions(x, vars), 0) << "idempotent";
  Tensor small({2, 10});
  EXPECT_THROW(canonicalize_quaternions(small, vars), dgcs::Error) << "a pose past the end of x";
}

TEST(NnData, AFlippedSolutionIsTheSameSolution) {
  // q and -q are the same rotation: the Pick-and-Place constraints agree (docs/constraints.md),
  // so canonicalizing never makes a reference solution infeasible.
  const dgcs::PickPlaceExample ex = dgcs::make_pick_place_example();
  const dgcs::PickPlaceProblem problem(ex.scene);
  std::vector<double> x = ex.x;
  for (int i = 3; i < 7; ++i) x[i] = -x[i];
  for (int i = 10; i < 14; ++i) x[i] = -x[i];
  const double v0 = dgcs::check_violation(problem, ex.x.data()).max_violation();
  const double v1 = dgcs::check_violation(problem, x.data()).max_violation();
  EXPECT_LE(v0, dgcs::kFeasibilityTolerance);
  EXPECT_LE(v1, dgcs::kFeasibilityTolerance);
  EXPECT_NEAR(problem_violation_sq(problem, x.data(), nullptr), problem_violation_sq(problem, ex.x.data(), nullptr), 1e-12);
  EXPECT_GE(canonicalize_quaternions(x.data(), int(x.size()), problem.variables()), 1);
  EXPECT_GE(x[3], 0.0);
  EXPECT_GE(x[10], 0.0);
}

struct HeldOutFixture {
  dgcs::PickPlaceExample ex = dgcs::make_pick_place_example();
  dgcs::PickPlaceProblem problem{ex.scene};
  GanModel model;
  HeldOutSet set;
  std::vector<float> g;
  HeldOutFixture() {
    GanModelConfig mc;
    mc.x_dim = problem.num_variables();
    mc.z_dim = 4;
    mc.tau_shape = {1, 8, 8};
    mc.encoder_channels = {2};
    mc.feature_dim = 4;
    mc.generator_hidden = {16};
    mc.critic_hidden = {16};
    mc.head = head_for_variables(problem.variables(), problem.lower(), problem.upper());
    model = make_gan_model(mc);
    set.tau = Tensor({3, 1, 8, 8});
    dgcs::PhiloxStream rng(3, 0);
    for (float& v : set.tau.values()) v = float(rng.uniform());
    set.problems = {&problem, &problem, &problem};
    g.resize(std::size_t(conditional_param_count(model.generator)));
    init_params(model.generator, 1, kInitStreamGenerator, g.data());
  }
};

TEST(NnData, TheHeldOutMetricIsTheMeanSquareAndTheMedianMaxViolation) {
  HeldOutFixture f;
  dgcs::cpu::CpuNnBackend be;
  const int n = 5;
  const HeldOutMetric m = evaluate_held_out(be, f.model, f.g.data(), f.set, n, 11);
  EXPECT_EQ(m.seeds, 15);
  // the direct computation: z of scene s from stream kHeldOutStream + s
  std::vector<double> sq, mv;
  std::vector<float> x(std::size_t(n) * 28);
  for (int s = 0; s < 3; ++s) {
    sample_generator(be, f.model, f.g.data(), f.set.tau.data() + 64 * s, n, 11, kHeldOutStream + std::uint64_t(s), x.data());
    for (int i = 0; i < n; ++i) {
      std::vector<double> xd(x.begin() + 28 * i, x.begin() + 28 * (i + 1));
      sq.push_back(problem_violation_sq(f.problem, xd.data(), nullptr));
      mv.push_back(dgcs::check_violation(f.problem, xd.data()).max_violation());
    }
  }
  double mean = 0;
  for (double v : sq) mean += v / 15;
  std::sort(mv.begin(), mv.end());
  EXPECT_NEAR(m.mean_sq, mean, 1e-12 * (1 + mean));
  EXPECT_EQ(m.median_max_violation, mv[7]);
  EXPECT_GT(m.mean_sq, 0);
  // repeatable; moves with the parameters
  const HeldOutMetric again = evaluate_held_out(be, f.model, f.g.data(), f.set, n, 11);
  EXPECT_EQ(again.mean_sq, m.mean_sq);
  EXPECT_EQ(again.median_max_violation, m.median_max_violation);
  std::vector<float> g2 = f.g;
  for (float& v : g2) v *= 1.1f;
  const HeldOutMetric moved = evaluate_held_out(be, f.model, g2.data(), f.set, n, 11);
  EXPECT_NE(moved.mean_sq, m.mean_sq);
  // an even count: the mean of the two middle values
  HeldOutSet two = f.set;
  two.problems.resize(2);
  two.tau = Tensor({2, 1, 8, 8}, std::vector<float>(f.set.tau.values().begin(), f.set.tau.values().begin() + 128));
  const HeldOutMetric even = evaluate_held_out(be, f.model, f.g.data(), two, 2, 11);
  EXPECT_EQ(even.seeds, 4);
  // refusals
  HeldOutSet bad = f.set;
  bad.problems.pop_back();
  EXPECT_THROW(evaluate_held_out(be, f.model, f.g.data(), bad, n, 11), dgcs::Error);
  EXPECT_THROW(evaluate_held_out(be, f.model, f.g.data(), f.set, 0, 11), dgcs::Error);
}

// The held-out metric checks a seed as the projection starts from it: a mobile base's yaw one
// turn off its bounds is the same heading, so it is no bound violation of ~2 pi (as it read before).
TEST(NnData, HeldOutMetricWrapsBaseYawsAsTheProjectionDoes) {
  const dgcs::Scene scene = dgcs::sample_handover_scene(3);
  const dgcs::HandoverProblem P(scene);
  const int d = P.num_variables();
  std::vector<double> mid(static_cast<size_t>(d));
  for (int k = 0; k < d; ++k) mid[size_t(k)] = double(float(0.5 * (P.lower()[size_t(k)] + P.upper()[size_t(k)])));
  std::vector<double> turned = mid;
  const int yaw_b = P.variable("r_b").offset + 2;
  turned[size_t(yaw_b)] = double(float(mid[size_t(yaw_b)] - 2 * 3.141592653589793));
  HeldOutSet set;
  set.problems = {&P};
  const HeldOutMetric m = held_out_metric(set, 1, d, [&](std::int64_t, float* x) {
    for (int k = 0; k < d; ++k) x[k] = float(turned[size_t(k)]);
  });
  const double wrapped = dgcs::check_violation(P, dgcs::wrap_seed_yaws(P, turned).data()).max_violation();
  const double unwrapped = dgcs::check_violation(P, turned.data()).max_violation();
  EXPECT_EQ(m.median_max_violation, wrapped);
  EXPECT_GT(unwrapped, 5.0);  // the bound violation the metric no longer sees
  EXPECT_LT(m.median_max_violation, unwrapped);
}

}  // namespace
