// The reference network backend: dgcs::nn::NnBackend on the CPU reference ops (nn_ops.h,
// nn_net.h, nn_gan.h), deterministic: the ops use nn_parallel.h's threads (set_num_threads; 1 by
// default) and give the same bits for every thread count.
#pragma once

#include "dgcs/cpu/nn_gan.h"
#include "dgcs/nn/nn_backend.h"

namespace dgcs::cpu {

class CpuNnBackend final : public dgcs::nn::NnBackend {
 public:
  std::string name() const override { return "cpu"; }
  void generator_forward(const dgcs::nn::ConditionalNet& G, const float* params, const float* z, const float* tau, int batch,
                         float* x) override;
  void generator_backward(const dgcs::nn::ConditionalNet& G, const float* params, const float* dx, float* grad) override;
  void critic_forward(const dgcs::nn::ConditionalNet& D, const float* params, const float* x, const float* tau, int batch,
                      float* score, float* dx) override;
  dgcs::nn::CriticLossValues critic_loss_grad(const dgcs::nn::ConditionalNet& D, const float* params, const float* x_real,
                                              const float* x_fake, const float* eps, const float* tau, int batch, float lambda,
                                              float* grad) override;
  void adam_step(const dgcs::nn::AdamConfig& config, dgcs::nn::AdamState& state, float* params, const float* grad,
                 std::int64_t n) override;

 private:
  nn::CondData<float> gen_, critic_;
  nn::CriticData<float> loss_;
  std::vector<float> ones_;
  bool gen_ready_ = false;
};

}  // namespace dgcs::cpu
