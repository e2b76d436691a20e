#include "dgcs/cpu/nn_backend.h"

#include <algorithm>

#include "dgcs/cpu/nn_ops.h"
#include "dgcs/error.h"

namespace dgcs::cpu {

void CpuNnBackend::generator_forward(const dgcs::nn::ConditionalNet& G, const float* params, const float* z, const float* tau,
                                     int batch, float* x) {
  nn::cond_forward(G, params, z, tau, batch, gen_);
  const std::size_t n = gen_.mlp.act.back().size();
  std::copy(gen_.output(), gen_.output() + n, x);
  gen_ready_ = true;
}

void CpuNnBackend::generator_backward(const dgcs::nn::ConditionalNet& G, const float* params, const float* dx, float* grad) {
  DGCS_CHECK(gen_ready_, "CpuNnBackend::generator_backward: no generator_forward to go back through");
  std::fill(grad, grad + dgcs::nn::conditional_param_count(G), 0.f);
  nn::cond_backward(G, params, dx, gen_, grad, static_cast<float*>(nullptr));
}

void CpuNnBackend::critic_forward(const dgcs::nn::ConditionalNet& D, const float* params, const float* x, const float* tau, int batch,
                                  float* score, float* dx) {
  nn::cond_forward(D, params, x, tau, batch, critic_);
  std::copy(critic_.output(), critic_.output() + batch, score);
  if (dx) {
    ones_.assign(std::size_t(batch), 1.f);
    nn::cond_backward(D, params, ones_.data(), critic_, static_cast<float*>(nullptr), dx);
  }
}

dgcs::nn::CriticLossValues CpuNnBackend::critic_loss_grad(const dgcs::nn::ConditionalNet& D, const float* params,
                                                          const float* x_real, const float* x_fake, const float* eps,
                                                          const float* tau, int batch, float lambda, float* grad) {
  const nn::CriticLoss<float> l = nn::critic_loss_grad(D, params, x_real, x_fake, eps, tau, batch, lambda, grad, loss_);
  dgcs::nn::CriticLossValues v;
  v.d_real = l.d_real, v.d_fake = l.d_fake, v.gp = l.gp, v.grad_norm = l.grad_norm, v.loss = l.loss;
  return v;
}

void CpuNnBackend::adam_step(const dgcs::nn::AdamConfig& config, dgcs::nn::AdamState& state, float* params, const float* grad,
                             std::int64_t n) {
  DGCS_CHECK(std::int64_t(state.m.size()) == n && std::int64_t(state.v.size()) == n,
             "CpuNnBackend::adam_step: the state's buffers do not match the parameter count");
  ++state.step;
  nn::adam_update(config, state.step, n, params, grad, state.m.data(), state.v.data());
}

}  // namespace dgcs::cpu
