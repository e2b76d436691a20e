// The small learning test of issue 6 that can fail, and the trainer's determinism and resume.
//
// A toy conditional manifold: each instance is a circle in the plane (centre c, radius r); its
// conditioning image tau (1 x 16 x 16) shows the disc, antialiased, and goes through the same
// image path as the real model (strided convs, then the MLPs). The data are points on 64 training
// circles. A short WGAN-GP run with the analytic term beta E phi(x~)^2, phi = |x~ - c| - r, must,
// on 4 held-out circles, (a) bring the mean |phi| of the generator's samples below 0.3 x that of
// the untrained generator, and (b) cover each circle: the samples' angles around c fill at least
// 7 of 8 bins with >= 5 % each.
//
// Numbers (seed 7, 2000 generator steps, ~22 s on one core of the development machine): mean
// |phi| 0.426 -> 0.052 (0.12 x), 8 of 8 bins full on every held-out circle. Seeds 8, 9, 10 gave
// 0.23 x, 0.16 x, 0.11 x and 8, 8, 7 bins. The two controls below show that the checks can fail:
// without the critic (the data-free objective eq. (3), adversarial weight 0) the samples fall
// onto the circles (0.16 x) but collapse to one point each (1 bin of 8 full): (b) fails; with
// beta = 0 and only 20 steps the mean |phi| stays at 0.52 x: (a) fails. (And with the analytic
// term's gradient sign flipped in the trainer, the run diverges and both fail.)
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dgcs/backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_gan.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"
#include "nn_toy_circles.h"

namespace {

using namespace dgcs::nn;

using namespace dgcs_test_toy;


struct Eval {
  double mean_abs_phi = 0;
  int worst_bins = 8;  // the fewest bins holding >= 5 % over the circles
  std::vector<std::vector<double>> bin_share;
};

Eval evaluate(dgcs::cpu::CpuNnBackend& be, const GanModel& m, const std::vector<float>& g, const std::vector<Circle>& circles, int n) {
  Eval e;
  std::vector<float> tau(kImg * kImg), x(std::size_t(2 * n));
  double sum = 0;
  for (std::size_t k = 0; k < circles.size(); ++k) {
    const Circle& c = circles[k];
    render_disc(c, tau.data());
    sample_generator(be, m, g.data(), tau.data(), n, 99, k, x.data());
    std::vector<double> bins(8, 0.0);
    for (int i = 0; i < n; ++i) {
      const double dx = x[2 * i] - c.cx, dy = x[2 * i + 1] - c.cy;
      sum += std::fabs(std::hypot(dx, dy) - c.r);
      const double a = std::atan2(dy, dx) + kPi;  // [0, 2 pi]
      bins[std::size_t(std::min(7, int(a / (2 * kPi) * 8)))] += 1.0 / n;
    }
    int full = 0;
    for (double b : bins) full += b >= 0.05;
    e.worst_bins = std::min(e.worst_bins, full);
    e.bin_share.push_back(bins);
  }
  e.mean_abs_phi = sum / (double(n) * circles.size());
  return e;
}

std::vector<Circle> test_circles() {
  dgcs::PhiloxStream rng(12345, 0);
  std::vector<Circle> c;
  for (int i = 0; i < 4; ++i) c.push_back(random_circle(rng));
  return c;
}

struct RunResult {
  Eval before, after;
  double seconds = 0;
};

// Trains the toy from cfg for `iterations` generator steps, printing a learning curve (every 500
// steps: the critic's Wasserstein estimate, the generator's terms, and the held-out metrics).
RunResult run_toy(const GanTrainConfig& cfg, int iterations) {
  const Toy toy = make_toy(64, 32, 1);
  const CirclePhi phi(toy.circles);
  dgcs::cpu::CpuNnBackend be;
  GanTrainer tr(toy_model(), cfg, be, toy.data, &phi);
  const std::vector<Circle> tests = test_circles();
  RunResult r;
  r.before = evaluate(be, tr.model(), tr.generator_params(), tests, 400);
  const auto t0 = std::chrono::steady_clock::now();
  for (int it = 0; it < iterations; ++it) {
    const GanStepLog l = tr.step();
    if ((it + 1) % 500 == 0) {
      const Eval e = evaluate(be, tr.model(), tr.generator_params(), tests, 400);
      std::printf("  step %5lld: W %.4f, gp %.4f, |grad D| %.3f, G: -D %.4f, phi^2 %.5f; held out: mean |phi| %.4f, full bins %d\n",
                  (long long)l.iteration, l.critic.d_real - l.critic.d_fake, l.critic.gp, l.critic.grad_norm, l.gen_adversarial,
                  l.gen_analytic, e.mean_abs_phi, e.worst_bins);
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.after = evaluate(be, tr.model(), tr.generator_params(), tests, 400);
  return r;
}

void print_result(const char* what, const RunResult& r) {
  std::printf("%s: mean |phi| %.4f -> %.4f (%.3f x), full bins (worst circle) %d -> %d, %.1f s\n", what, r.before.mean_abs_phi,
              r.after.mean_abs_phi, r.after.mean_abs_phi / r.before.mean_abs_phi, r.before.worst_bins, r.after.worst_bins, r.seconds);
  for (const auto& b : r.after.bin_share) {
    std::printf("  bins:");
    for (double v : b) std::printf(" %.3f", v);
    std::printf("\n");
  }
}

TEST(NnLearning, ToyCirclesTheSamplesReachTheManifoldAndCoverIt) {
  const RunResult r = run_toy(toy_config(), 2000);
  print_result("WGAN-GP + beta phi^2", r);
  EXPECT_LT(r.after.mean_abs_phi, 0.3 * r.before.mean_abs_phi) << "(a): the samples did not move onto the circles";
  EXPECT_GE(r.after.worst_bins, 7) << "(b): a held-out circle is not covered (mode collapse)";
}

TEST(NnLearning, ControlWithoutTheCriticTheSamplesCollapse) {
  // eq. (3) alone: beta phi^2 and no adversarial term. phi falls, coverage fails.
  GanTrainConfig cfg = toy_config();
  cfg.adversarial_weight = 0;
  const RunResult r = run_toy(cfg, 300);
  print_result("phi^2 only", r);
  EXPECT_LT(r.after.mean_abs_phi, 0.5 * r.before.mean_abs_phi);
  EXPECT_LT(r.after.worst_bins, 7) << "the coverage check must fail for a collapsed generator";
}

TEST(NnLearning, ControlWithoutBetaAndFewStepsTheSamplesStayOff) {
  GanTrainConfig cfg = toy_config();
  cfg.beta = 0;
  const RunResult r = run_toy(cfg, 20);
  print_result("beta 0, 20 steps", r);
  EXPECT_GT(r.after.mean_abs_phi, 0.3 * r.before.mean_abs_phi) << "the violation check must fail for an untrained generator";
}

// ---- the trainer ----

struct Small {
  Toy toy = make_toy(6, 8, 3);
  CirclePhi phi{toy.circles};
  GanModel model = toy_model();
  GanTrainConfig cfg;
  Small() {
    cfg = toy_config();
    cfg.batch = 8;
    cfg.critic_steps = 2;
  }
};

TEST(NnTrainer, TheSameSeedGivesTheSameRun) {
  Small s;
  dgcs::cpu::CpuNnBackend b1, b2, b3;
  GanTrainer t1(s.model, s.cfg, b1, s.toy.data, &s.phi), t2(s.model, s.cfg, b2, s.toy.data, &s.phi);
  GanTrainConfig other = s.cfg;
  other.seed += 1;
  GanTrainer t3(s.model, other, b3, s.toy.data, &s.phi);
  EXPECT_EQ(t1.generator_params(), t2.generator_params());
  EXPECT_NE(t1.generator_params(), t3.generator_params());
  for (int i = 0; i < 3; ++i) {
    const GanStepLog a = t1.step(), b = t2.step();
    t3.step();
    EXPECT_EQ(a.critic.loss, b.critic.loss);
    EXPECT_EQ(a.gen_loss, b.gen_loss);
  }
  EXPECT_EQ(t1.generator_params(), t2.generator_params());
  EXPECT_EQ(t1.critic_params(), t2.critic_params());
  EXPECT_NE(t1.critic_params(), t3.critic_params());
}

TEST(NnTrainer, AResumedRunContinuesExactly) {
  Small s;
  dgcs::cpu::CpuNnBackend b1, b2, b3;
  GanTrainer whole(s.model, s.cfg, b1, s.toy.data, &s.phi);
  for (int i = 0; i < 4; ++i) whole.step();
  GanTrainer first(s.model, s.cfg, b2, s.toy.data, &s.phi);
  first.step();
  first.step();
  std::vector<dgcs::VariableInfo> vars(1);
  vars[0].name = "x";
  vars[0].kind = "point";
  vars[0].size = 2;
  const Checkpoint c = decode_checkpoint(encode_checkpoint(first.checkpoint("toy-circles", vars)));
  GanTrainer resumed(c, b3, s.toy.data, &s.phi);
  EXPECT_EQ(resumed.iteration(), 2);
  resumed.step();
  resumed.step();
  EXPECT_EQ(resumed.generator_params(), whole.generator_params());
  EXPECT_EQ(resumed.critic_params(), whole.critic_params());
  Checkpoint no_state = c;
  no_state.has_training_state = false;
  EXPECT_THROW(GanTrainer(no_state, b3, s.toy.data, &s.phi), dgcs::Error);
}

TEST(NnTrainer, SamplingIsDeterministicAndIndependentOfTheChunkSize) {
  Small s;
  dgcs::cpu::CpuNnBackend be;
  GanTrainer t(s.model, s.cfg, be, s.toy.data, &s.phi);
  const int n = 50;
  std::vector<float> a(2 * n), b(2 * n), c(2 * n);
  sample_generator(be, s.model, t.generator_params().data(), s.toy.data.tau.data(), n, 1, 0, a.data(), 256);
  sample_generator(be, s.model, t.generator_params().data(), s.toy.data.tau.data(), n, 1, 0, b.data(), 7);
  sample_generator(be, s.model, t.generator_params().data(), s.toy.data.tau.data(), n, 1, 1, c.data(), 256);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // rows 20 .. 49 drawn alone (first_row: a device's slice of the set) are the whole set's
  std::vector<float> tail(2 * 30);
  sample_generator(be, s.model, t.generator_params().data(), s.toy.data.tau.data(), 30, 1, 0, tail.data(), 7, 20);
  EXPECT_EQ(tail, std::vector<float>(a.begin() + 40, a.end()));
}

TEST(NnTrainer, RefusesWhatDoesNotFit) {
  Small s;
  dgcs::cpu::CpuNnBackend be;
  EXPECT_THROW(GanTrainer(s.model, s.cfg, be, s.toy.data, nullptr), dgcs::Error) << "beta > 0 needs phi";
  GanDataset bad = s.toy.data;
  bad.instance[3] = 6;
  EXPECT_THROW(GanTrainer(s.model, s.cfg, be, bad, &s.phi), dgcs::Error) << "instance out of range";
  bad = s.toy.data;
  bad.tau = Tensor({6, 1, 8, 8});
  EXPECT_THROW(GanTrainer(s.model, s.cfg, be, bad, &s.phi), dgcs::Error) << "tau of another shape";
  GanTrainConfig cfg = s.cfg;
  cfg.critic_steps = 0;
  EXPECT_THROW(GanTrainer(s.model, cfg, be, s.toy.data, &s.phi), dgcs::Error) << "an adversarial run without critic steps";
}

}  // namespace
