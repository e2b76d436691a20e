// The network backend interface the training loop (dgcs/nn/gan_trainer.h) runs against: the CPU
// reference (cpu/nn_backend.h) now, a CUDA backend later, with the same signatures. Host pointers,
// float32, batches row-major; the parameters are flat buffers in model.h's layout.
// A backend keeps the activations of its last generator_forward for generator_backward (one
// generator in flight at a time), so it is not shared between threads.
#pragma once

#include <cstdint>
#include <string>

#include "dgcs/nn/model.h"
#include "dgcs/nn/train_config.h"

namespace dgcs::nn {

struct CriticLossValues {
  float d_real = 0, d_fake = 0;  // E D(x), E D(x~)
  float gp = 0;                  // E (||grad_x D(x^)|| - 1)^2
  float grad_norm = 0;           // E ||grad_x D(x^)||
  float loss = 0;                // d_fake - d_real + lambda gp
};

class NnBackend {
 public:
  virtual ~NnBackend() = default;
  virtual std::string name() const = 0;

  // x = G(z, tau): z batch x z_dim, tau batch x tau_shape, x batch x x_dim. Keeps the activations.
  virtual void generator_forward(const ConditionalNet& G, const float* params, const float* z, const float* tau, int batch,
                                 float* x) = 0;
  // grad (overwritten) = d (sum_b dx_b . x_b) / d params, through the last generator_forward.
  virtual void generator_backward(const ConditionalNet& G, const float* params, const float* dx, float* grad) = 0;
  // score[b] = D(x_b, tau_b) and, with dx non-null, dx[b] = d D(x_b, tau_b) / d x_b; the parameters
  // are not differentiated.
  virtual void critic_forward(const ConditionalNet& D, const float* params, const float* x, const float* tau, int batch,
                              float* score, float* dx) = 0;
  // The WGAN-GP critic loss at (x_real, x_fake, x^ = eps x_real + (1 - eps) x_fake) and its exact
  // gradient with respect to the critic's parameters (grad overwritten).
  virtual CriticLossValues critic_loss_grad(const ConditionalNet& D, const float* params, const float* x_real,
                                            const float* x_fake, const float* eps, const float* tau, int batch,
                                            float lambda, float* grad) = 0;
  // One Adam step on n parameters (state.step is incremented first).
  virtual void adam_step(const AdamConfig& config, AdamState& state, float* params, const float* grad, std::int64_t n) = 0;
};

}  // namespace dgcs::nn
