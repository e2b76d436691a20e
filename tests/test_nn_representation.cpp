// What the critic sees (issue 10; docs/nn.md, "What the critic sees"): the critic input form
// c = enc(x) and its backward against finite differences, and, on real solutions of every task
// (mode seeds of the dataset sequence projected with Ipopt, as the datasets are made), that no data
// cluster straddles a cut of the representation: for every pair of solutions, the distance of the
// encoded rotations is bounded by their rotation distance, and that of the encoded base yaws by
// the wrapped angle difference. Controls on the same rows show the old representation fails it:
// quaternions made w >= 0 put rotations a few degrees apart ~2 apart in R^4 (the top-grasp family,
// w = 0 exactly for a 180-degree grasp), and raw yaws at +-pi put bases a few degrees apart ~2 pi
// apart.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "dgcs/cpu/nn_gan.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/nn/model.h"
#include "dgcs/projection/pool.h"
#include "dgcs/scenes/task.h"

namespace {

using namespace dgcs::nn;
constexpr double kPi = 3.14159265358979323846;

CriticInput every_kind() {
  CriticInput c;
  c.segments.push_back({InputKind::kAffine, 0, 3, {0.1f, -0.2f, 0.3f}, {0.5f, 2.f, 0.05f}});
  c.segments.push_back({InputKind::kRotation, 3, 4, {}, {}});
  c.segments.push_back({InputKind::kAngle, 7, 1, {2.5f}, {}});
  c.segments.push_back({InputKind::kAffine, 8, 2, {0.f, 1.f}, {1.f, 0.25f}});
  return c;
}

TEST(NnCriticInput, BackwardIsTheTransposedJacobian) {
  const CriticInput enc = every_kind();
  const int n = 10, cd = critic_input_dim(enc, n), B = 3;
  ASSERT_EQ(cd, 3 + 6 + 2 + 2);
  dgcs::PhiloxStream rng(5, 1);
  std::vector<double> x(std::size_t(B) * n), g(std::size_t(B) * cd), dx(x.size());
  for (double& v : x) v = rng.uniform(-1.5, 1.5);
  for (double& v : g) v = rng.normal();
  dgcs::cpu::nn::critic_input_backward(enc, n, x.data(), B, g.data(), dx.data());
  auto f = [&](const std::vector<double>& xx) {  // g . enc(x)
    std::vector<double> c(std::size_t(B) * cd);
    dgcs::cpu::nn::critic_input_forward(enc, n, xx.data(), B, c.data());
    double s = 0;
    for (std::size_t i = 0; i < c.size(); ++i) s += g[i] * c[i];
    return s;
  };
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::vector<double> a = x, b = x;
    a[i] += 1e-6, b[i] -= 1e-6;
    const double fd = (f(a) - f(b)) / 2e-6;
    EXPECT_NEAR(dx[i], fd, 1e-7 * (1 + std::fabs(fd))) << "x[" << i << "]";
  }
  // the forward: the rotation is R(q)'s first two columns, the same for -q; the angle (cos, sin)
  std::vector<double> q = {0, 0, 0, 0.3, 0.5, -0.1, std::sqrt(0.65), 2.5 + kPi / 2, 0, 0};
  std::vector<double> c(static_cast<std::size_t>(cd)), c2(static_cast<std::size_t>(cd));
  dgcs::cpu::nn::critic_input_forward(enc, n, q.data(), 1, c.data());
  EXPECT_NEAR(c[3], 1 - 2 * (0.01 + 0.65), 1e-12);                    // R00
  EXPECT_NEAR(c[4], 2 * (0.5 * -0.1 + 0.3 * std::sqrt(0.65)), 1e-12);  // R10
  EXPECT_NEAR(c[9], 0, 1e-12);
  EXPECT_NEAR(c[10], 1, 1e-12);
  for (int k = 3; k < 7; ++k) q[std::size_t(k)] = -q[std::size_t(k)];
  dgcs::cpu::nn::critic_input_forward(enc, n, q.data(), 1, c2.data());
  for (int k = 3; k < 9; ++k) EXPECT_EQ(c[std::size_t(k)], c2[std::size_t(k)]);
}

TEST(NnCriticInput, RefusesSegmentsThatDoNotTileX) {
  CriticInput c = every_kind();
  EXPECT_NO_THROW(validate_critic_input(c, 10));
  EXPECT_THROW(validate_critic_input(c, 11), dgcs::Error);
  c.segments[1].size = 3;
  EXPECT_THROW(validate_critic_input(c, 10), dgcs::Error);
  c = every_kind();
  c.segments[0].b[1] = 0;
  EXPECT_THROW(validate_critic_input(c, 10), dgcs::Error);
  // the model JSON carries it
  GanModelConfig mc;
  mc.x_dim = 10;
  mc.encoder_channels = {};
  mc.tau_shape = {3};
  mc.critic_input = every_kind();
  const GanModel m = make_gan_model(mc);
  EXPECT_EQ(m.critic.side_dim, 13);
  const GanModel back = model_from_json(model_to_json(m));
  EXPECT_EQ(model_to_json(back), model_to_json(m));
  ASSERT_EQ(back.critic_input.segments.size(), 4u);
  EXPECT_EQ(back.critic_input.segments[2].a, std::vector<float>{2.5f});
}

// Real solutions: for `scenes` scenes of the task, one mode seed per mode (round-robin, up to
// `per_scene`), projected with Ipopt in this process; the feasible ones.
std::vector<std::vector<double>> real_solutions(const dgcs::TaskSpec& task, int scenes, int per_scene,
                                                std::unique_ptr<dgcs::Problem>& last_problem) {
  std::vector<std::vector<double>> out;
  for (int s = 0; s < scenes; ++s) {
    const dgcs::Scene scene = task.sample_scene(1000 + std::uint64_t(s), dgcs::Difficulty::kEasy);
    std::unique_ptr<dgcs::Problem> problem = task.make_problem(scene);
    const std::vector<int> modes = task.modes(*problem);
    dgcs::PhiloxStream rng(77, std::uint64_t(s));
    std::vector<std::vector<double>> seeds;
    for (int i = 0; i < per_scene; ++i) seeds.push_back(task.mode_seed(*problem, modes[std::size_t(i) % modes.size()], rng));
    dgcs::ProjectionOptions opt;
    for (const auto& r : dgcs::project_all(*problem, seeds, 0, opt))
      if (r.feasible) out.push_back(r.x);
    last_problem = std::move(problem);
  }
  return out;
}

double norm_diff(const double* a, const double* b, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}

TEST(NnCriticInput, NoClusterOfRealSolutionsStraddlesACut) {
  int w_cut_pairs = 0, yaw_cut_pairs = 0;
  for (const char* name : {"pick-place", "handover", "assembly"}) {
    const dgcs::TaskSpec& task = dgcs::task_spec(name);
    std::unique_ptr<dgcs::Problem> problem;
    const std::vector<std::vector<double>> xs = real_solutions(task, 4, 12, problem);
    ASSERT_GE(xs.size(), 16u) << name << ": too few feasible solutions to test on";
    const int n = problem->num_variables();
    std::vector<float> rows;
    for (const auto& x : xs)
      for (double v : x) rows.push_back(float(v));
    const CriticInput enc = critic_input_for_variables(problem->variables(), n, rows.data(), std::int64_t(xs.size()));
    const int cd = critic_input_dim(enc, n);
    std::vector<double> xd(xs.size() * std::size_t(n)), c(xs.size() * std::size_t(cd));
    for (std::size_t i = 0; i < xs.size(); ++i) std::copy(xs[i].begin(), xs[i].end(), xd.begin() + std::int64_t(i) * n);
    dgcs::cpu::nn::critic_input_forward(enc, n, xd.data(), int(xs.size()), c.data());
    // the old form: quaternions made w >= 0
    std::vector<double> canon = xd;
    for (std::size_t i = 0; i < xs.size(); ++i) canonicalize_quaternions(canon.data() + std::int64_t(i) * n, n, problem->variables());
    int c_at = 0;
    for (const InputSegment& s : enc.segments) {
      const int out = input_kind_out_size(s.kind, s.size);
      for (std::size_t i = 0; i < xs.size(); ++i)
        for (std::size_t j = i + 1; j < xs.size(); ++j) {
          const double* xi = xd.data() + std::int64_t(i) * n + s.offset;
          const double* xj = xd.data() + std::int64_t(j) * n + s.offset;
          const double* ci = c.data() + std::int64_t(i) * cd + c_at;
          const double* cj = c.data() + std::int64_t(j) * cd + c_at;
          if (s.kind == InputKind::kRotation) {
            // |q_i . q_j| = cos(theta / 2); ||R_i - R_j||_F = 2 sqrt(2) sin(theta / 2) bounds two columns
            double dot = 0;
            for (int k = 0; k < 4; ++k) dot += xi[k] * xj[k];
            const double sin_half = std::sqrt(std::max(0.0, 1 - dot * dot));
            ASSERT_LE(norm_diff(ci, cj, 6), 2 * std::sqrt(2.0) * sin_half + 1e-6) << name << " rows " << i << ", " << j;
            const double* qi = canon.data() + std::int64_t(i) * n + s.offset;
            const double* qj = canon.data() + std::int64_t(j) * n + s.offset;
            if (sin_half < std::sin(10 * kPi / 360) && norm_diff(qi, qj, 4) > 1.5) ++w_cut_pairs;  // < 10 deg apart, far in R^4
          } else if (s.kind == InputKind::kAngle) {
            const double d = std::remainder(xi[0] - xj[0], 2 * kPi);
            ASSERT_LE(norm_diff(ci, cj, 2), std::fabs(d) + 1e-6) << name << " rows " << i << ", " << j;
            // the control: the yaw as an angle in (-pi, pi] (the base box keeps B's stored yaw in
            // [150, 210] deg, so the stored value itself no longer crosses +-pi)
            const double ai = std::atan2(std::sin(xi[0]), std::cos(xi[0])), aj = std::atan2(std::sin(xj[0]), std::cos(xj[0]));
            if (std::fabs(d) < 10 * kPi / 180 && std::fabs(ai - aj) > 6) ++yaw_cut_pairs;
          }
        }
      c_at += out;
    }
  }
  // the controls: the old forms put near neighbours far apart in these data
  std::printf("pairs < 10 deg apart split by w >= 0: %d; bases < 10 deg apart split at +-pi: %d\n", w_cut_pairs, yaw_cut_pairs);
  EXPECT_GT(w_cut_pairs, 0) << "no rotation pair near w = 0 in the data: the control shows nothing";
  EXPECT_GT(yaw_cut_pairs, 0) << "no base pair near +-pi in the data: the control shows nothing";
}

}  // namespace
