// The toy conditional manifold of the learning tests (test_nn_learning.cpp, test_nn_data_parallel.cpp):
// each instance a circle in the plane (centre c, radius r), its conditioning image tau (1 x 16 x 16)
// the antialiased disc, the data points on the circles, phi = |x - c| - r as the analytic term.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dgcs/backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"

namespace dgcs_test_toy {

using namespace dgcs::nn;

constexpr int kImg = 16;
constexpr double kExtent = 1.5;  // the image spans [-1.5, 1.5]^2
constexpr double kPi = 3.14159265358979323846;

struct Circle {
  double cx, cy, r;
};

inline void render_disc(const Circle& c, float* img) {
  const double px = 2 * kExtent / kImg;
  for (int i = 0; i < kImg; ++i)
    for (int j = 0; j < kImg; ++j) {
      const double x = -kExtent + (j + 0.5) * px, y = kExtent - (i + 0.5) * px;
      const double d = std::hypot(x - c.cx, y - c.cy);
      img[i * kImg + j] = float(std::min(1.0, std::max(0.0, 0.5 + (c.r - d) / px)));
    }
}

inline Circle random_circle(dgcs::PhiloxStream& rng) {
  Circle c;
  c.cx = rng.uniform(-0.4, 0.4);
  c.cy = rng.uniform(-0.4, 0.4);
  c.r = rng.uniform(0.35, 0.8);
  return c;
}

struct Toy {
  std::vector<Circle> circles;
  GanDataset data;
};

inline Toy make_toy(int instances, int points_per_instance, std::uint64_t seed) {
  Toy t;
  dgcs::PhiloxStream rng(seed, 0);
  t.data.tau = Tensor({instances, 1, kImg, kImg});
  t.data.x = Tensor({std::int64_t(instances) * points_per_instance, 2});
  for (int k = 0; k < instances; ++k) {
    const Circle c = random_circle(rng);
    t.circles.push_back(c);
    render_disc(c, t.data.tau.data() + std::int64_t(k) * kImg * kImg);
    for (int p = 0; p < points_per_instance; ++p) {
      const double a = rng.uniform(0, 2 * kPi);
      const std::int64_t row = std::int64_t(k) * points_per_instance + p;
      t.data.x[2 * row] = float(c.cx + c.r * std::cos(a));
      t.data.x[2 * row + 1] = float(c.cy + c.r * std::sin(a));
      t.data.instance.push_back(k);
    }
  }
  return t;
}

// phi = |x - c| - r; sq = phi^2, grad = 2 phi (x - c) / |x - c|.
class CirclePhi final : public dgcs::ProblemBatch {
 public:
  explicit CirclePhi(const std::vector<Circle>& c) : circles_(c) {}
  int num_variables() const override { return 2; }
  int instances() const override { return int(circles_.size()); }
  bool scaled() const override { return false; }
  void violation_sq(const float* x, const int* instance, int batch, float* sq, float* grad, void*) const override {
    for (int b = 0; b < batch; ++b) {
      const Circle& c = circles_[std::size_t(instance[b])];
      const double dx = x[2 * b] - c.cx, dy = x[2 * b + 1] - c.cy;
      const double d = std::max(1e-9, std::hypot(dx, dy));
      const double phi = d - c.r;
      sq[b] = float(phi * phi);
      grad[2 * b] = float(2 * phi * dx / d);
      grad[2 * b + 1] = float(2 * phi * dy / d);
    }
  }

 private:
  const std::vector<Circle>& circles_;
};

inline GanModel toy_model() {
  GanModelConfig c;
  c.x_dim = 2;
  c.z_dim = 4;
  c.tau_shape = {1, kImg, kImg};
  c.encoder_channels = {4, 8};
  c.encoder_kernel = 4;
  c.feature_dim = 16;
  c.generator_hidden = {64, 64};
  c.critic_hidden = {64, 64};
  c.slope = 0.2f;
  return make_gan_model(c);
}

inline GanTrainConfig toy_config() {
  GanTrainConfig c;
  c.batch = 64;
  c.critic_steps = 5;
  c.lambda_gp = 1;
  c.beta = 30;
  c.adam_generator = {1e-3, 0.5, 0.9, 1e-8};
  c.adam_critic = {1e-3, 0.5, 0.9, 1e-8};
  c.seed = 7;
  return c;
}

}  // namespace dgcs_test_toy
