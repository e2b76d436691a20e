// Gradient checks of the CPU reference network library, in double precision on random inputs:
// every op's input and parameter gradients, whole networks, the gradient penalty's parameter
// gradient (the frozen-mask pass of docs/nn.md), the critic and generator losses of eq. (6) and
// the analytic term of a Problem, all against central differences. The forwards themselves are
// checked against direct formulas (a gradient check alone only shows forward and backward agree).
//
// Tolerance. Central differences with step h = 1e-6 on a loss L of order 1..10: the truncation
// error is h^2 / 6 |L'''| ~ 1e-12 and the rounding error ~ 1e-16 |L| / h ~ 1e-9, so
// |analytic - numeric| <= 1e-6 (1 + |analytic|) leaves a margin of ~1000x for rounding, while a
// wrong term (a missing factor, a transposed index) is off by O(1). Piecewise-linear kinks: the
// inputs of the leaky ReLU op are kept 1e-3 away from 0; inside networks a pre-activation would
// have to lie within ~1e-6 of 0 to flip under the step (fixed seeds; none does).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "dgcs/cpu/nn_gan.h"
#include "dgcs/cpu/nn_net.h"
#include "dgcs/cpu/nn_ops.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"
#include "dgcs/nn/model.h"
#include "dgcs/problem/pick_place_problem.h"
#include "fixtures.h"

namespace {

using namespace dgcs::cpu::nn;
using dgcs::nn::ConditionalNet;
using dgcs::nn::CriticInput;
using dgcs::nn::HeadKind;
using dgcs::nn::HeadSegment;
using dgcs::nn::Layer;
using dgcs::nn::Net;
using Vec = std::vector<double>;

constexpr double kStep = 1e-6;
constexpr double kTol = 1e-6;

Vec random_vec(std::size_t n, std::uint64_t seed, double lo = -1, double hi = 1) {
  dgcs::PhiloxStream rng(seed, 0);
  Vec v(n);
  for (double& x : v) x = rng.uniform(lo, hi);
  return v;
}

double dot(const Vec& a, const Vec& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// Central differences of f with respect to every element of v, against `analytic`.
// Returns the number of mismatches (the first few are reported).
int check_grad(const std::string& what, Vec& v, const Vec& analytic, const std::function<double()>& f) {
  EXPECT_EQ(v.size(), analytic.size()) << what;
  int bad = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double keep = v[i];
    v[i] = keep + kStep;
    const double fp = f();
    v[i] = keep - kStep;
    const double fm = f();
    v[i] = keep;
    const double num = (fp - fm) / (2 * kStep);
    if (std::fabs(num - analytic[i]) > kTol * (1 + std::fabs(analytic[i]))) {
      if (++bad <= 5) ADD_FAILURE() << what << "[" << i << "]: analytic " << analytic[i] << ", numeric " << num;
    }
  }
  return bad;
}

// ---- forwards against direct formulas ----

TEST(NnOps, LinearForwardIsTheFormula) {
  const int B = 3, I = 7, O = 5;
  const Vec x = random_vec(B * I, 1), w = random_vec(O * I, 2), b = random_vec(O, 3);
  Vec y(B * O);
  linear_forward(x.data(), B, I, O, w.data(), b.data(), y.data());
  for (int n = 0; n < B; ++n)
    for (int o = 0; o < O; ++o) {
      double s = b[o];
      for (int i = 0; i < I; ++i) s += w[o * I + i] * x[n * I + i];
      EXPECT_NEAR(y[n * O + o], s, 1e-14);
    }
}

// The direct definition of a padded strided cross-correlation, bounds checked per tap.
Vec conv_direct(const Conv2dGeom& g, const Vec& x, int B, const Vec& w, const Vec& b) {
  Vec y(std::size_t(B) * g.o * g.ho() * g.wo());
  for (int n = 0; n < B; ++n)
    for (int o = 0; o < g.o; ++o)
      for (int i = 0; i < g.ho(); ++i)
        for (int j = 0; j < g.wo(); ++j) {
          double s = b[o];
          for (int c = 0; c < g.c; ++c)
            for (int p = 0; p < g.k; ++p)
              for (int q = 0; q < g.k; ++q) {
                const int ih = i * g.stride - g.pad + p, iw = j * g.stride - g.pad + q;
                if (ih >= 0 && ih < g.h && iw >= 0 && iw < g.w)
                  s += w[((o * g.c + c) * g.k + p) * g.k + q] * x[((n * g.c + c) * g.h + ih) * g.w + iw];
              }
          y[((n * g.o + o) * g.ho() + i) * g.wo() + j] = s;
        }
  return y;
}

std::vector<Conv2dGeom> conv_cases() {
  // c, h, w, o, k, stride, pad: odd and even sizes, strides 1..3, padding 0..2.
  return {{2, 7, 6, 3, 3, 1, 1}, {3, 8, 9, 2, 4, 2, 1}, {1, 5, 5, 2, 2, 3, 0}, {2, 6, 7, 2, 5, 2, 2}, {1, 4, 4, 1, 1, 1, 0}};
}

TEST(NnOps, Conv2dForwardIsTheDirectFormula) {
  for (const Conv2dGeom& g : conv_cases()) {
    const int B = 2;
    const Vec x = random_vec(std::size_t(B) * g.c * g.h * g.w, 4), w = random_vec(std::size_t(g.o) * g.c * g.k * g.k, 5),
              b = random_vec(g.o, 6);
    Vec y(std::size_t(B) * g.o * g.ho() * g.wo());
    conv2d_forward(g, x.data(), B, w.data(), b.data(), y.data());
    const Vec ref = conv_direct(g, x, B, w, b);
    for (std::size_t i = 0; i < y.size(); ++i) ASSERT_NEAR(y[i], ref[i], 1e-13) << "k" << g.k << " s" << g.stride << " p" << g.pad << " at " << i;
  }
}

TEST(NnOps, HeadAndLayerNormForwardsAreTheFormulas) {
  std::vector<HeadSegment> segs(3);
  segs[0] = {HeadKind::kAffine, 0, 2, {0.5f, -1.f}, {2.f, 0.25f}};
  segs[1] = {HeadKind::kUnit, 2, 4, {}, {}};
  segs[2] = {HeadKind::kTanhBox, 6, 2, {-1.f, 0.f}, {3.f, 0.5f}};
  const Vec x = random_vec(2 * 8, 7, -2, 2);
  Vec y(16);
  head_forward(segs, x.data(), 2, 8, y.data());
  for (int b = 0; b < 2; ++b) {
    const double* xb = x.data() + 8 * b;
    const double* yb = y.data() + 8 * b;
    EXPECT_NEAR(yb[0], 0.5 + 2 * xb[0], 1e-15);
    EXPECT_NEAR(yb[1], -1 + 0.25 * xb[1], 1e-15);
    const double r = std::sqrt(xb[2] * xb[2] + xb[3] * xb[3] + xb[4] * xb[4] + xb[5] * xb[5]);
    for (int i = 2; i < 6; ++i) EXPECT_NEAR(yb[i], xb[i] / r, 1e-11);
    EXPECT_NEAR(yb[6], -1 + 4 * (std::tanh(xb[6]) + 1) / 2, 1e-15);
    EXPECT_NEAR(yb[7], 0.5 * (std::tanh(xb[7]) + 1) / 2, 1e-15);
  }
  // The map between the network's output and the projection's variables, both ways: a unit
  // quaternion (w first) given to the unit head comes back unchanged, so x~ needs no conversion.
  {
    const double q[4] = {0.5, -0.5, 0.5, 0.5};
    double r[4];
    const std::vector<HeadSegment> unit = {{HeadKind::kUnit, 0, 4, {}, {}}};
    head_forward(unit, q, 1, 4, r);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(r[i], q[i], 1e-12);
  }
  // layer norm with gain 1, bias 0: every row has mean 0 and (biased) variance var / (var + eps).
  const int n = 6;
  const Vec xl = random_vec(3 * n, 8, -3, 3), ones(n, 1.0), zeros(n, 0.0);
  Vec yl(3 * n);
  layer_norm_forward(xl.data(), 3, n, ones.data(), zeros.data(), 1e-5, yl.data());
  for (int b = 0; b < 3; ++b) {
    double mu = 0, m2 = 0, var = 0;
    for (int i = 0; i < n; ++i) mu += xl[b * n + i] / n;
    for (int i = 0; i < n; ++i) var += (xl[b * n + i] - mu) * (xl[b * n + i] - mu) / n;
    double my = 0;
    for (int i = 0; i < n; ++i) my += yl[b * n + i] / n;
    for (int i = 0; i < n; ++i) m2 += yl[b * n + i] * yl[b * n + i] / n;
    EXPECT_NEAR(my, 0, 1e-14);
    EXPECT_NEAR(m2, var / (var + 1e-5), 1e-12);
  }
}

// ---- op gradients ----

TEST(NnGrad, Linear) {
  const int B = 3, I = 6, O = 4;
  Vec x = random_vec(B * I, 10), w = random_vec(O * I, 11), b = random_vec(O, 12);
  const Vec c = random_vec(B * O, 13);  // L = c . y
  auto loss = [&] {
    Vec y(B * O);
    linear_forward(x.data(), B, I, O, w.data(), b.data(), y.data());
    return dot(c, y);
  };
  Vec dx(B * I), dw(O * I, 0.0), db(O, 0.0);
  linear_backward(x.data(), B, I, O, w.data(), c.data(), dx.data(), dw.data(), db.data());
  EXPECT_EQ(check_grad("dx", x, dx, loss), 0);
  EXPECT_EQ(check_grad("dw", w, dw, loss), 0);
  EXPECT_EQ(check_grad("db", b, db, loss), 0);
}

TEST(NnGrad, Conv2d) {
  for (const Conv2dGeom& g : conv_cases()) {
    const int B = 2;
    Vec x = random_vec(std::size_t(B) * g.c * g.h * g.w, 20), w = random_vec(std::size_t(g.o) * g.c * g.k * g.k, 21),
        b = random_vec(g.o, 22);
    const Vec c = random_vec(std::size_t(B) * g.o * g.ho() * g.wo(), 23);
    auto loss = [&] {
      Vec y(c.size());
      conv2d_forward(g, x.data(), B, w.data(), b.data(), y.data());
      return dot(c, y);
    };
    Vec dx(x.size()), dw(w.size(), 0.0), db(b.size(), 0.0);
    conv2d_backward(g, x.data(), B, w.data(), c.data(), dx.data(), dw.data(), db.data());
    const std::string tag = "k" + std::to_string(g.k) + "s" + std::to_string(g.stride) + "p" + std::to_string(g.pad);
    EXPECT_EQ(check_grad(tag + " dx", x, dx, loss), 0);
    EXPECT_EQ(check_grad(tag + " dw", w, dw, loss), 0);
    EXPECT_EQ(check_grad(tag + " db", b, db, loss), 0);
  }
}

TEST(NnGrad, ActivationsConcatReductions) {
  const int n = 40;
  Vec x = random_vec(n, 30, -2, 2);
  for (double& v : x)
    if (std::fabs(v) < 1e-3) v = 0.5;  // away from the kink
  const Vec c = random_vec(n, 31);
  for (double slope : {0.0, 0.2}) {
    auto loss = [&] {
      Vec y(n);
      leaky_relu_forward(x.data(), n, slope, y.data());
      return dot(c, y);
    };
    Vec dx(n);
    leaky_relu_backward(x.data(), n, slope, c.data(), dx.data());
    EXPECT_EQ(check_grad("leaky_relu dx, slope " + std::to_string(slope), x, dx, loss), 0);
  }
  {
    auto loss = [&] {
      Vec y(n);
      tanh_forward(x.data(), n, y.data());
      return dot(c, y);
    };
    Vec y(n), dx(n);
    tanh_forward(x.data(), n, y.data());
    tanh_backward(y.data(), n, c.data(), dx.data());
    EXPECT_EQ(check_grad("tanh dx", x, dx, loss), 0);
  }
  {
    const int B = 4, na = 3, nb = 5;
    Vec a = random_vec(B * na, 32), b = random_vec(B * nb, 33);
    const Vec cc = random_vec(B * (na + nb), 34);
    auto loss = [&] {
      Vec y(B * (na + nb));
      concat_forward(a.data(), na, b.data(), nb, B, y.data());
      return dot(cc, y);
    };
    Vec da(a.size()), db(b.size());
    concat_backward(cc.data(), na, nb, B, da.data(), db.data());
    EXPECT_EQ(check_grad("concat da", a, da, loss), 0);
    EXPECT_EQ(check_grad("concat db", b, db, loss), 0);
  }
  {
    Vec a = random_vec(n, 35);
    const Vec t = random_vec(n, 36);
    auto loss = [&] { return mean_squared_error(a.data(), t.data(), n, static_cast<double*>(nullptr)); };
    Vec da(n);
    mean_squared_error(a.data(), t.data(), n, da.data());
    EXPECT_EQ(check_grad("mse da", a, da, loss), 0);
    EXPECT_NEAR(sum(a.data(), n), mean(a.data(), n) * n, 1e-12);
    double s = 0;
    for (double v : a) s += v;
    EXPECT_NEAR(sum(a.data(), n), s, 1e-12);
  }
}

TEST(NnGrad, LayerNorm) {
  const int B = 3, n = 7;
  Vec x = random_vec(B * n, 40, -2, 2), gain = random_vec(n, 41, 0.5, 1.5), bias = random_vec(n, 42);
  const Vec c = random_vec(B * n, 43);
  auto loss = [&] {
    Vec y(B * n);
    layer_norm_forward(x.data(), B, n, gain.data(), bias.data(), 1e-5, y.data());
    return dot(c, y);
  };
  Vec dx(B * n), dg(n, 0.0), dbias(n, 0.0);
  layer_norm_backward(x.data(), B, n, gain.data(), 1e-5, c.data(), dx.data(), dg.data(), dbias.data());
  EXPECT_EQ(check_grad("layer_norm dx", x, dx, loss), 0);
  EXPECT_EQ(check_grad("layer_norm dgain", gain, dg, loss), 0);
  EXPECT_EQ(check_grad("layer_norm dbias", bias, dbias, loss), 0);
}

TEST(NnGrad, Head) {
  std::vector<HeadSegment> segs(3);
  segs[0] = {HeadKind::kAffine, 0, 3, {0.f, 1.f, -1.f}, {1.f, 0.5f, 2.f}};
  segs[1] = {HeadKind::kUnit, 3, 4, {}, {}};
  segs[2] = {HeadKind::kTanhBox, 7, 3, {-2.9f, -1.8f, 0.f}, {2.9f, 1.8f, 3.7f}};
  const int B = 3, n = 10;
  Vec x = random_vec(B * n, 50, -1.5, 1.5);
  const Vec c = random_vec(B * n, 51);
  auto loss = [&] {
    Vec y(B * n);
    head_forward(segs, x.data(), B, n, y.data());
    return dot(c, y);
  };
  Vec dx(B * n);
  head_backward(segs, x.data(), B, n, c.data(), dx.data());
  EXPECT_EQ(check_grad("head dx", x, dx, loss), 0);
}

// ---- whole networks ----

// A small conditional net with every layer kind: conv encoder (stride 2, padding), flatten,
// linear, layer norm, leaky ReLU, tanh, and a head.
ConditionalNet small_generator() {
  ConditionalNet g;
  g.side_dim = 3;
  g.encoder.input = {2, 6, 8};
  g.encoder.layers = {Layer::conv2d(2, 3, 3, 2, 1), Layer::leaky_relu(0.2f), Layer::conv2d(3, 2, 2, 1, 0), Layer::tanh(),
                      Layer::flatten(), Layer::linear(2 * 2 * 3, 5), Layer::leaky_relu(0.1f)};
  g.mlp.input = {3 + 5};
  std::vector<HeadSegment> segs(3);
  segs[0] = {HeadKind::kAffine, 0, 2, {0.f, 1.f}, {1.f, 0.5f}};
  segs[1] = {HeadKind::kUnit, 2, 4, {}, {}};
  segs[2] = {HeadKind::kTanhBox, 6, 1, {-1.f}, {2.f}};
  g.mlp.layers = {Layer::linear(8, 9), Layer::layer_norm(), Layer::leaky_relu(0.2f), Layer::linear(9, 7), Layer::make_head(segs)};
  return g;
}

TEST(NnGrad, ConditionalNetParamsAndSide) {
  const ConditionalNet g = small_generator();
  const int B = 3;
  Vec params = random_vec(std::size_t(dgcs::nn::conditional_param_count(g)), 60, -0.7, 0.7);
  Vec side = random_vec(B * 3, 61);
  const Vec tau = random_vec(B * 2 * 6 * 8, 62);
  const Vec c = random_vec(B * 7, 63);
  CondData<double> d;
  auto loss = [&] {
    cond_forward(g, params.data(), side.data(), tau.data(), B, d);
    double s = 0;
    for (int i = 0; i < B * 7; ++i) s += c[i] * d.output()[i];
    return s;
  };
  loss();
  Vec dp(params.size(), 0.0), dside(side.size());
  cond_backward(g, params.data(), c.data(), d, dp.data(), dside.data());
  EXPECT_EQ(check_grad("params", params, dp, loss), 0);
  EXPECT_EQ(check_grad("side", side, dside, loss), 0);
}

// ---- the gradient penalty ----

// P(theta) = mean_b (||d D / d x_b|| - 1)^2 from a plain forward and first-order input gradient.
double penalty_plain(const Net& mlp, const Vec& params, const Vec& input, int B, int dx) {
  NetData<double> d;
  net_forward(mlp, params.data(), input.data(), B, d);
  const Vec ones(B, 1.0);
  Vec gin(input.size());
  net_backward(mlp, params.data(), ones.data(), d, static_cast<double*>(nullptr), gin.data());
  const int in = int(input.size() / B);
  double p = 0;
  for (int b = 0; b < B; ++b) {
    double sq = 0;
    for (int j = 0; j < dx; ++j) sq += gin[b * in + j] * gin[b * in + j];
    p += (std::sqrt(sq) - 1) * (std::sqrt(sq) - 1);
  }
  return p / B;
}

Net critic_mlp(int in, float slope2) {
  Net n;
  n.input = {in};
  n.layers = {Layer::linear(in, 12), Layer::leaky_relu(0.2f), Layer::linear(12, 10), Layer::leaky_relu(slope2), Layer::linear(10, 1)};
  return n;
}

TEST(NnGrad, GradientPenaltyParamsMatchFiniteDifferences) {
  // x (3) and features (4); leaky ReLU and plain ReLU.
  for (float slope2 : {0.2f, 0.0f}) {
    const int B = 5, dx = 3, in = 7;
    const Net mlp = critic_mlp(in, slope2);
    Vec params = random_vec(std::size_t(dgcs::nn::net_param_count(mlp)), 70, -0.8, 0.8);
    const Vec input = random_vec(B * in, 71, -1.5, 1.5);
    GpData<double> ws;
    Vec grad(params.size(), 0.0);
    const double w = 1.7;  // the weight (lambda) scales the accumulated gradient
    const GpResult<double> r = gradient_penalty(mlp, params.data(), input.data(), B, dx, w, grad.data(), ws);
    EXPECT_NEAR(r.penalty, penalty_plain(mlp, params, input, B, dx), 1e-13);
    EXPECT_GT(r.penalty, 1e-3) << "a test where the penalty is not (close to) zero";
    for (double& g : grad) g /= w;
    EXPECT_EQ(check_grad("gp params, slope " + std::to_string(slope2), params, grad,
                         [&] { return penalty_plain(mlp, params, input, B, dx); }),
              0);
    // What docs/nn.md derives: biases and the feature columns of the first layer get nothing.
    for (const auto& p : dgcs::nn::net_params(mlp)) {
      if (p.is_weight) continue;
      for (std::int64_t i = 0; i < dgcs::nn::numel(p.shape); ++i) EXPECT_EQ(grad[std::size_t(p.offset + i)], 0.0) << p.name;
    }
    for (int o = 0; o < 12; ++o) {
      for (int j = dx; j < in; ++j) EXPECT_EQ(grad[std::size_t(o * in + j)], 0.0) << "feature column " << j;
    }
  }
}

TEST(NnGrad, GradientPenaltyThroughConvolutions) {
  // The frozen-mask pass is not specific to linear layers: x an image, conv + leaky ReLU + linear.
  Net mlp;
  mlp.input = {2, 5, 5};
  mlp.layers = {Layer::conv2d(2, 3, 3, 2, 1), Layer::leaky_relu(0.2f), Layer::flatten(), Layer::linear(3 * 3 * 3, 6),
                Layer::leaky_relu(0.2f), Layer::linear(6, 1)};
  const int B = 3, dx = 2 * 5 * 5;
  Vec params = random_vec(std::size_t(dgcs::nn::net_param_count(mlp)), 80, -0.6, 0.6);
  const Vec input = random_vec(B * dx, 81);
  GpData<double> ws;
  Vec grad(params.size(), 0.0);
  gradient_penalty(mlp, params.data(), input.data(), B, dx, 1.0, grad.data(), ws);
  EXPECT_EQ(check_grad("gp conv params", params, grad, [&] { return penalty_plain(mlp, params, input, B, dx); }), 0);
}

TEST(NnGrad, GradientPenaltyRefusesSmoothLayers) {
  Net mlp;
  mlp.input = {3};
  mlp.layers = {Layer::linear(3, 4), Layer::tanh(), Layer::linear(4, 1)};
  Vec params(std::size_t(dgcs::nn::net_param_count(mlp)), 0.1), input(6, 0.5), grad(params.size());
  GpData<double> ws;
  EXPECT_THROW(gradient_penalty(mlp, params.data(), input.data(), 2, 3, 1.0, grad.data(), ws), dgcs::Error);
}

// The conditional critic: an image encoder (conv, leaky ReLU, linear) and the MLP on [x, features].
ConditionalNet small_critic(int x_dim) {
  ConditionalNet d;
  d.side_dim = x_dim;
  d.encoder.input = {1, 6, 6};
  d.encoder.layers = {Layer::conv2d(1, 2, 3, 2, 1), Layer::leaky_relu(0.2f), Layer::flatten(), Layer::linear(2 * 3 * 3, 4),
                      Layer::leaky_relu(0.2f)};
  d.mlp = critic_mlp(x_dim + 4, 0.2f);
  return d;
}

// The critic loss from plain first-order passes: E D(x~) - E D(x) + lambda E (|grad_x D(x^)| - 1)^2.
double critic_loss_plain(const ConditionalNet& D, const Vec& params, const Vec& xr, const Vec& xf, const Vec& eps, const Vec& tau,
                         int B, double lambda, double* gp_out = nullptr) {
  const int dx = D.side_dim;
  CondData<double> d;
  cond_forward(D, params.data(), xr.data(), tau.data(), B, d);
  double real = 0, fake = 0, gp = 0;
  for (int b = 0; b < B; ++b) real += d.output()[b] / B;
  cond_forward(D, params.data(), xf.data(), tau.data(), B, d);
  for (int b = 0; b < B; ++b) fake += d.output()[b] / B;
  Vec hat(std::size_t(B) * dx), g(hat.size());
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < dx; ++j) hat[b * dx + j] = eps[b] * xr[b * dx + j] + (1 - eps[b]) * xf[b * dx + j];
  cond_forward(D, params.data(), hat.data(), tau.data(), B, d);
  const Vec ones(B, 1.0);
  cond_backward(D, params.data(), ones.data(), d, static_cast<double*>(nullptr), g.data());
  for (int b = 0; b < B; ++b) {
    double sq = 0;
    for (int j = 0; j < dx; ++j) sq += g[b * dx + j] * g[b * dx + j];
    gp += (std::sqrt(sq) - 1) * (std::sqrt(sq) - 1) / B;
  }
  if (gp_out) *gp_out = gp;
  return fake - real + lambda * gp;
}

TEST(NnGrad, CriticLossWithEncoderMatchesFiniteDifferences) {
  const int B = 4, dx = 3;
  const ConditionalNet D = small_critic(dx);
  Vec params = random_vec(std::size_t(dgcs::nn::conditional_param_count(D)), 90, -0.8, 0.8);
  const Vec xr = random_vec(B * dx, 91), xf = random_vec(B * dx, 92), eps = random_vec(B, 93, 0, 1), tau = random_vec(B * 36, 94, 0, 1);
  const double lambda = 10;
  CriticData<double> ws;
  Vec grad(params.size());
  const CriticLoss<double> l = critic_loss_grad(D, params.data(), xr.data(), xf.data(), eps.data(), tau.data(), B, lambda, grad.data(), ws);
  double gp_plain = 0;
  EXPECT_NEAR(l.loss, critic_loss_plain(D, params, xr, xf, eps, tau, B, lambda, &gp_plain), 1e-12);
  EXPECT_NEAR(l.gp, gp_plain, 1e-13);
  EXPECT_GT(gp_plain, 1e-3);
  EXPECT_EQ(check_grad("critic loss params", params, grad, [&] { return critic_loss_plain(D, params, xr, xf, eps, tau, B, lambda); }), 0);

  // The penalty alone, against its finite differences: the encoder's parameters (and every bias)
  // get exactly nothing from it, as docs/nn.md argues; finite differences agree (to ~1e-9).
  CriticData<double> ws0;
  Vec g0(params.size());
  critic_loss_grad(D, params.data(), xr.data(), xf.data(), eps.data(), tau.data(), B, 0.0, g0.data(), ws0);
  Vec gp_grad(params.size());
  for (std::size_t i = 0; i < params.size(); ++i) gp_grad[i] = (grad[i] - g0[i]) / lambda;
  const std::int64_t pe = dgcs::nn::encoder_param_count(D);
  for (std::int64_t i = 0; i < pe; ++i) EXPECT_EQ(gp_grad[std::size_t(i)], 0.0) << "encoder parameter " << i;
  auto gp_only = [&] {
    double gp = 0;
    critic_loss_plain(D, params, xr, xf, eps, tau, B, 0.0, &gp);
    return gp;
  };
  EXPECT_EQ(check_grad("gp alone, all critic params", params, gp_grad, gp_only), 0);
}

// ---- the generator loss and the analytic term ----

TEST(NnGrad, GeneratorLossMatchesFiniteDifferences) {
  const int B = 4;
  ConditionalNet G = small_generator();  // x_dim 7, tau [2][6][8]
  ConditionalNet D;
  D.side_dim = 7;
  D.encoder.input = {2, 6, 8};
  D.encoder.layers = {Layer::conv2d(2, 2, 3, 2, 1), Layer::leaky_relu(0.2f), Layer::flatten(), Layer::linear(2 * 3 * 4, 4)};
  D.mlp = critic_mlp(7 + 4, 0.2f);
  Vec gp = random_vec(std::size_t(dgcs::nn::conditional_param_count(G)), 100, -0.7, 0.7);
  const Vec dp = random_vec(std::size_t(dgcs::nn::conditional_param_count(D)), 101, -0.7, 0.7);
  const Vec z = random_vec(B * 3, 102), tau = random_vec(B * 2 * 6 * 8, 103);
  // A smooth analytic term: phi(x) = [x0^2 + x1 - 1, sin(x2) x6, |x|^2 - 2] per row.
  const AnalyticFn<double> phi = [](const double* x, int batch, double* sq, double* grad) {
    for (int b = 0; b < batch; ++b) {
      const double* r = x + 7 * b;
      double n2 = 0;
      for (int i = 0; i < 7; ++i) n2 += r[i] * r[i];
      const double f[3] = {r[0] * r[0] + r[1] - 1, std::sin(r[2]) * r[6], n2 - 2};
      sq[b] = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
      double* g = grad + 7 * b;
      for (int i = 0; i < 7; ++i) g[i] = 2 * f[2] * 2 * r[i];
      g[0] += 2 * f[0] * 2 * r[0];
      g[1] += 2 * f[0];
      g[2] += 2 * f[1] * std::cos(r[2]) * r[6];
      g[6] += 2 * f[1] * std::sin(r[2]);
    }
  };
  for (double beta : {0.0, 3.0}) {
    for (double adv : {1.0, 0.0}) {
      GenData<double> ws;
      Vec grad(gp.size());
      generator_loss_grad(G, gp.data(), D, dp.data(), CriticInput{}, z.data(), tau.data(), B, beta, adv, phi, grad.data(), ws);
      auto loss = [&] {
        GenData<double> w2;
        return generator_loss_grad(G, gp.data(), D, dp.data(), CriticInput{}, z.data(), tau.data(), B, beta, adv, phi, static_cast<double*>(nullptr), w2)
            .loss;
      };
      if (beta == 0 && adv == 0) continue;
      EXPECT_EQ(check_grad("generator loss, beta " + std::to_string(beta) + " adv " + std::to_string(adv), gp, grad, loss), 0);
    }
  }
}

TEST(NnGrad, AnalyticFnOfTheTestIsItsGradient) {
  // The phi of the generator test: its hand-written gradient against finite differences.
  // (So that the generator check above tests the generator, not the test's phi.)
  Vec x = random_vec(7, 110);
  const AnalyticFn<double> phi = [](const double* r, int, double* sq, double* g) {
    double n2 = 0;
    for (int i = 0; i < 7; ++i) n2 += r[i] * r[i];
    const double f[3] = {r[0] * r[0] + r[1] - 1, std::sin(r[2]) * r[6], n2 - 2};
    sq[0] = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
    for (int i = 0; i < 7; ++i) g[i] = 2 * f[2] * 2 * r[i];
    g[0] += 2 * f[0] * 2 * r[0];
    g[1] += 2 * f[0];
    g[2] += 2 * f[1] * std::cos(r[2]) * r[6];
    g[6] += 2 * f[1] * std::sin(r[2]);
  };
  double sq;
  Vec g(7);
  phi(x.data(), 1, &sq, g.data());
  EXPECT_EQ(check_grad("test phi", x, g, [&] {
              double s;
              Vec gg(7);
              phi(x.data(), 1, &s, gg.data());
              return s;
            }),
            0);
}

TEST(NnGrad, ProblemViolationGradientIsTwoJTransposePhi) {
  // The analytic term of the Pick-and-Place problem, from its exact Jacobian (inequalities as
  // max(0, phi)), against finite differences of ||phi(x)||^2 at random points.
  const dgcs::test::HandMade hm = dgcs::test::hand_made_pick_place();
  const dgcs::PickPlaceProblem P(hm.scene);
  dgcs::PhiloxStream rng(5, 0);
  for (int trial = 0; trial < 3; ++trial) {
    Vec x = dgcs::test::random_pick_place_x(rng, hm.scene, 0.05);
    Vec g(x.size());
    const double sq = dgcs::nn::problem_violation_sq(P, x.data(), g.data());
    EXPECT_GT(sq, 0.0);
    // ||phi||^2 is of order 1..100 here (rounding ~1e-16 * 100 / 1e-6 = 1e-8): tolerance 1e-5
    // relative. max(0, phi_ineq)^2 is C^1, and random points lie away from the distance kinks.
    int bad = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double keep = x[i];
      x[i] = keep + kStep;
      const double fp = dgcs::nn::problem_violation_sq(P, x.data(), nullptr);
      x[i] = keep - kStep;
      const double fm = dgcs::nn::problem_violation_sq(P, x.data(), nullptr);
      x[i] = keep;
      const double num = (fp - fm) / (2 * kStep);
      if (std::fabs(num - g[i]) > 1e-5 * (1 + std::fabs(g[i]))) {
        ++bad;
        ADD_FAILURE() << "trial " << trial << " x[" << i << "]: analytic " << g[i] << ", numeric " << num;
      }
    }
    EXPECT_EQ(bad, 0);
  }
}

}  // namespace
