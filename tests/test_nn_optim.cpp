// Adam against a hand computation, and the initialization: deterministic for a seed, He/Kaiming
// uniform with the gain of the activation that follows, biases zero.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dgcs/cpu/nn_backend.h"
#include "dgcs/cpu/nn_ops.h"
#include "dgcs/nn/model.h"

namespace {

using namespace dgcs::nn;

// Two parameters p0 = (1, -2), gradients g1 = (0.5, -1), g2 = (0.1, 2), g3 = (-0.3, 0);
// lr 0.1, beta1 0.9, beta2 0.999, eps 1e-8.
// Step 1: m = 0.1 g1, v = 0.001 g1^2, so m^ = g1 and v^ = g1^2 and p1 = p0 - 0.1 g1 / (|g1| + 1e-8):
//   p1 = (1 - 0.1 * 0.5 / 0.50000001, -2 + 0.1 * 1 / 1.00000001) = (0.900000002, -1.900000001).
// Step 2, first parameter: m = 0.9 * 0.05 + 0.1 * 0.1 = 0.055, v = 0.999 * 0.00025 + 0.001 * 0.01
//   = 0.00025975; m^ = 0.055 / 0.19, v^ = 0.00025975 / 0.001999; p2 = p1 - 0.1 m^ / (sqrt(v^) + 1e-8)
//   = 0.8196959063846518.
// Step 3 and the second parameter the same way (evaluated in double, in a separate script).
const double kExpected[3][2] = {{0.900000002, -1.900000001},
                                {0.8196959063846518, -1.9366103534720749},
                                {0.7986246117635081, -1.9649102620009304}};
const double kGrad[3][2] = {{0.5, -1.0}, {0.1, 2.0}, {-0.3, 0.0}};

TEST(NnAdam, MatchesAHandComputation) {
  const AdamConfig c{0.1, 0.9, 0.999, 1e-8};
  double p[2] = {1.0, -2.0}, m[2] = {0, 0}, v[2] = {0, 0};
  float pf[2] = {1.f, -2.f}, mf[2] = {0, 0}, vf[2] = {0, 0};
  for (int t = 0; t < 3; ++t) {
    const float gf[2] = {float(kGrad[t][0]), float(kGrad[t][1])};
    dgcs::cpu::nn::adam_update(c, t + 1, 2, p, kGrad[t], m, v);
    dgcs::cpu::nn::adam_update(c, t + 1, 2, pf, gf, mf, vf);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(p[i], kExpected[t][i], 1e-15) << "step " << t + 1 << " parameter " << i;
      // float32: ~6e-8 relative rounding per operation over some 20 operations, the last step
      // divided by sqrt(v^) ~ 0.36: 5e-6 (some 80 ulps of 0.8) bounds it.
      EXPECT_NEAR(pf[i], kExpected[t][i], 5e-6) << "float, step " << t + 1 << " parameter " << i;
    }
  }
  EXPECT_NEAR(m[0], 0.0195, 1e-15);
  EXPECT_NEAR(v[1], 0.004994001, 1e-15);
  // A zero gradient from the start leaves the parameter exactly where it is (0 / (0 + eps)).
  double q = 5.0, mq = 0, vq = 0;
  const double zero = 0.0;
  for (int t = 1; t <= 3; ++t) dgcs::cpu::nn::adam_update(c, t, 1, &q, &zero, &mq, &vq);
  EXPECT_EQ(q, 5.0);
}

TEST(NnAdam, BackendCountsStepsAndChecksBuffers) {
  dgcs::cpu::CpuNnBackend be;
  const AdamConfig c{0.1, 0.9, 0.999, 1e-8};
  NetState s = make_net_state(be, {1.f, -2.f});
  for (int t = 0; t < 3; ++t) {
    const float g[2] = {float(kGrad[t][0]), float(kGrad[t][1])};
    be.upload(s.grads.data(), g, sizeof g, {});
    be.adam_step(c, s, {});
  }
  EXPECT_EQ(adam_to_host(s).step, 3);
  EXPECT_NEAR(params_to_host(s)[0], kExpected[2][0], 5e-6);
  s.adam_v = Array<float>(be, 3);
  EXPECT_THROW(be.adam_step(c, s, {}), dgcs::Error);
}

ConditionalNet init_net() {
  ConditionalNet n;
  n.side_dim = 4;
  n.encoder.input = {3, 8, 8};
  n.encoder.layers = {Layer::conv2d(3, 32, 3, 1, 1), Layer::leaky_relu(0.2f), Layer::flatten(), Layer::linear(32 * 64, 8)};
  n.mlp.input = {12};
  n.mlp.layers = {Layer::linear(12, 400), Layer::layer_norm(), Layer::leaky_relu(0.0f), Layer::linear(400, 10)};
  return n;
}

TEST(NnInit, DeterministicForASeed) {
  const ConditionalNet n = init_net();
  const std::size_t np = std::size_t(conditional_param_count(n));
  std::vector<float> a(np), b(np), c(np), d(np);
  init_params(n, 42, 0, a.data());
  init_params(n, 42, 0, b.data());
  init_params(n, 43, 0, c.data());
  init_params(n, 42, 1, d.data());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c) << "another seed";
  EXPECT_NE(a, d) << "another stream";
}

TEST(NnInit, HeUniformWithTheGainOfTheNextActivation) {
  const ConditionalNet n = init_net();
  std::vector<float> p(std::size_t(conditional_param_count(n)));
  init_params(n, 7, 0, p.data());
  for (const ParamInfo& q : conditional_params(n)) {
    const std::int64_t cnt = numel(q.shape);
    const float* w = p.data() + q.offset;
    if (q.name == "encoder.0.bias" || q.name == "encoder.3.bias" || q.name == "mlp.0.bias" || q.name == "mlp.1.bias" || q.name == "mlp.3.bias") {
      for (std::int64_t i = 0; i < cnt; ++i) EXPECT_EQ(w[i], 0.f) << q.name;
      continue;
    }
    if (q.name == "mlp.1.weight") {  // the layer norm's gain
      for (std::int64_t i = 0; i < cnt; ++i) EXPECT_EQ(w[i], 1.f) << q.name;
      continue;
    }
    // fan_in and the gain: conv (27, leaky 0.2), encoder linear (2048, none), mlp.0 (12, ReLU
    // after the layer norm), mlp.3 (400, none).
    double fan_in = 0, gain = 1;
    if (q.name == "encoder.0.weight") fan_in = 27, gain = std::sqrt(2.0 / (1 + 0.04));
    if (q.name == "encoder.3.weight") fan_in = 2048;
    if (q.name == "mlp.0.weight") fan_in = 12, gain = std::sqrt(2.0);
    if (q.name == "mlp.3.weight") fan_in = 400;
    ASSERT_GT(fan_in, 0) << q.name;
    const double bound = gain * std::sqrt(3.0 / fan_in);
    double var = 0, mx = 0;
    for (std::int64_t i = 0; i < cnt; ++i) var += double(w[i]) * w[i] / cnt, mx = std::max(mx, std::fabs(double(w[i])));
    EXPECT_LE(mx, bound) << q.name;
    EXPECT_GT(mx, 0.95 * bound) << q.name;
    // U(-b, b) has variance b^2 / 3; the mean of n squares has a relative standard deviation of
    // 0.89 / sqrt(n), 3 % for the smallest tensor here (n = 864): 10 % is more than 3 sigma.
    EXPECT_NEAR(var, bound * bound / 3, 0.1 * bound * bound / 3) << q.name << " (" << cnt << " values)";
  }
}

}  // namespace
