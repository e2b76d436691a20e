// The network contract's port (issue 10): the training step and the sampler on today's CPU
// backend give bit-identical results to the code path before the port. The golden hashes below
// were recorded by this test on the pre-port trainer (commit "test_nn_port: golden hashes of the
// pre-port training path"), on the development machine (x86-64, g++ 12, -O3, no -ffast-math);
// the ported path must reproduce them bit for bit. The setup exercises every op of a training
// step: a conv encoder on tau, leaky ReLU, linear layers, a head with affine / tanh_box / unit
// segments, the critic's loss with the gradient penalty, the generator's adversarial and analytic
// terms, Adam with beta1 > 0 on both networks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include "dgcs/backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/gan_trainer.h"

namespace {

using namespace dgcs::nn;

constexpr int kDim = 9;  // position (3), quat_wxyz (4), two joints

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  void add(const std::vector<float>& v) { add(v.data(), v.size() * sizeof(float)); }
  void add(float f) { add(&f, sizeof f); }
};

// rows: position on a sphere of radius 0.5 around a centre from tau's instance, a random unit
// quaternion (either sign), joints in (-1, 1).
GanDataset port_data(int instances, int rows_per_instance, std::vector<float>& centres) {
  GanDataset d;
  dgcs::PhiloxStream rng(42, 0);
  d.tau = Tensor({instances, 2, 8, 16});
  for (std::int64_t i = 0; i < d.tau.size(); ++i) d.tau[i] = float(rng.uniform());
  d.x = Tensor({std::int64_t(instances) * rows_per_instance, kDim});
  centres.clear();
  for (int k = 0; k < instances; ++k) {
    const float c[3] = {float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(0, 1))};
    centres.insert(centres.end(), c, c + 3);
    for (int r = 0; r < rows_per_instance; ++r) {
      float* x = d.x.data() + (std::int64_t(k) * rows_per_instance + r) * kDim;
      double v[3], n = 0;
      for (double& a : v) a = rng.normal(), n += a * a;
      for (int j = 0; j < 3; ++j) x[j] = c[j] + float(0.5 * v[j] / std::sqrt(n));
      double q[4];
      n = 0;
      for (double& a : q) a = rng.normal(), n += a * a;
      for (int j = 0; j < 4; ++j) x[3 + j] = float(q[j] / std::sqrt(n));
      x[7] = float(rng.uniform(-1, 1));
      x[8] = float(rng.uniform(-1, 1));
      d.instance.push_back(k);
    }
  }
  return d;
}

// sq = (|p - c|^2 - 0.25)^2 + (j0 + j1)^2: smooth, exact gradient.
class PortPhi final : public dgcs::ProblemBatch {
 public:
  explicit PortPhi(const std::vector<float>& c) : c_(c) {}
  int num_variables() const override { return kDim; }
  int instances() const override { return int(c_.size() / 3); }
  bool scaled() const override { return false; }
  void violation_sq(const float* x, const int* instance, int batch, float* sq, float* grad, void*) const override {
    for (int b = 0; b < batch; ++b) {
      const float* r = x + std::size_t(b) * kDim;
      const float* c = c_.data() + 3 * instance[b];
      double d2 = 0;
      for (int j = 0; j < 3; ++j) d2 += double(r[j] - c[j]) * double(r[j] - c[j]);
      const double e = d2 - 0.25, s = double(r[7]) + double(r[8]);
      sq[b] = float(e * e + s * s);
      float* g = grad + std::size_t(b) * kDim;
      for (int j = 0; j < kDim; ++j) g[j] = 0;
      for (int j = 0; j < 3; ++j) g[j] = float(4 * e * (double(r[j]) - double(c[j])));
      g[7] = g[8] = float(2 * s);
    }
  }

 private:
  const std::vector<float>& c_;
};

GanModel port_model() {
  GanModelConfig c;
  c.x_dim = kDim;
  c.z_dim = 5;
  c.tau_shape = {2, 8, 16};
  c.encoder_channels = {3, 4};
  c.encoder_kernel = 4;
  c.feature_dim = 8;
  c.generator_hidden = {24, 24};
  c.critic_hidden = {20, 20};
  c.slope = 0.2f;
  HeadSegment pos{HeadKind::kAffine, 0, 3, {0.f, 0.f, 0.5f}, {1.f, 1.f, 0.5f}};
  HeadSegment quat{HeadKind::kUnit, 3, 4, {}, {}};
  HeadSegment joints{HeadKind::kTanhBox, 7, 2, {-1.f, -1.f}, {1.f, 1.f}};
  c.head = {pos, quat, joints};
  return make_gan_model(c);
}

GanTrainConfig port_config() {
  GanTrainConfig c;
  c.batch = 16;
  c.critic_steps = 3;
  c.lambda_gp = 10;
  c.beta = 2;
  c.adam_generator = {1e-3, 0.5, 0.9, 1e-8};
  c.adam_critic = {2e-3, 0.5, 0.9, 1e-8};
  c.seed = 11;
  return c;
}

// Golden values of the pre-port path (see the file comment).
constexpr std::uint64_t kGoldenTraining = 0xcfce37b18a6d1800ull;
constexpr std::uint64_t kGoldenSamples = 0x4141190c436fb3bbull;
constexpr int kSteps = 6;

TEST(NnPort, TrainingStepsBitIdenticalToThePrePortPath) {
  std::vector<float> centres;
  const GanDataset data = port_data(5, 12, centres);
  const PortPhi phi(centres);
  dgcs::cpu::CpuNnBackend be;
  GanTrainer tr(port_model(), port_config(), be, data, &phi);
  Fnv h;
  for (int s = 0; s < kSteps; ++s) {
    const GanStepLog l = tr.step();
    h.add(l.critic.loss), h.add(l.critic.d_real), h.add(l.critic.d_fake), h.add(l.critic.gp), h.add(l.critic.grad_norm);
    h.add(l.gen_adversarial), h.add(l.gen_analytic), h.add(l.gen_loss);
  }
  const Checkpoint c = tr.checkpoint("port", {});
  h.add(c.generator), h.add(c.critic);
  h.add(c.generator_adam.m), h.add(c.generator_adam.v), h.add(c.critic_adam.m), h.add(c.critic_adam.v);
  EXPECT_EQ(c.generator_adam.step, kSteps);
  EXPECT_EQ(c.critic_adam.step, kSteps * port_config().critic_steps);
  std::printf("training hash 0x%016llx\n", (unsigned long long)h.h);
  EXPECT_EQ(h.h, kGoldenTraining) << "the training path changed its bits";

  std::vector<float> x(std::size_t(37) * kDim);
  sample_generator(be, tr.model(), tr.generator().params.data(), data.tau.data() + 2 * 2 * 8 * 16, 37, 5, 3, x.data(), 8);
  Fnv hs;
  hs.add(x);
  std::printf("samples hash 0x%016llx\n", (unsigned long long)hs.h);
  EXPECT_EQ(hs.h, kGoldenSamples) << "the sampling path changed its bits";
}

}  // namespace
