// The losses of eq. (6) on the CPU, with their exact gradients (docs/nn.md derives them):
//   critic:    L_D = E D(x~, tau) - E D(x, tau) + lambda E (||grad_x D(x^, tau)|| - 1)^2,
//              x^ = eps x + (1 - eps) x~, eps ~ U(0, 1) per sample (Gulrajani et al.);
//   generator: L_G = -w E D(G(z, tau), tau) + beta E ||phi(G(z, tau); tau)||^2 (w: the adversarial
//              weight, 1 in eq. (6)).
// The gradient penalty's parameter gradient needs no second-order engine: the critic's MLP is
// piecewise linear, so grad_x D is a product of weights and frozen 0/slope masks and
// d/dW_l (||g|| - 1)^2 = delta_l xi_{l-1}^T, where delta is the ordinary backward pass of D and xi
// the forward pass of the masked linear network (no biases) started from the input tangent
// [2 (||g|| - 1) g / ||g||, 0]. Biases, the feature columns of the first layer and the encoder get
// nothing from the penalty: they only move the masks.
#pragma once

#include <functional>
#include <vector>

#include "dgcs/cpu/nn_net.h"

namespace dgcs::cpu::nn {

template <class T>
struct GpResult {
  T penalty = 0;         // mean_b (||g_b|| - 1)^2
  T mean_grad_norm = 0;  // mean_b ||g_b||
};
template <class T>
struct GpData {
  NetData<T> net;
  std::vector<T> ones, ginput, xi, xi_next;
};
// The penalty of an MLP (linear, leaky_relu, conv2d, flatten layers; scalar output) at `batch`
// inputs whose first `dx` values are x (the rest, the features, are held fixed). Accumulates
// weight * d penalty / d params into dparams (nullable). At g = 0 the penalty's gradient is taken
// as 0 (it has no direction there).
template <class T>
GpResult<T> gradient_penalty(const Net& mlp, const T* params, const T* input, int batch, int dx, T weight, T* dparams, GpData<T>& ws);

template <class T>
struct CriticLoss {
  T d_real = 0, d_fake = 0;  // E D(x), E D(x~)
  T gp = 0;                  // E (||grad D(x^)|| - 1)^2
  T grad_norm = 0;           // E ||grad D(x^)||
  T loss = 0;                // d_fake - d_real + lambda gp; the Wasserstein estimate is d_real - d_fake
};
template <class T>
struct CriticData {
  NetData<T> enc, mlp;
  GpData<T> gp;
  std::vector<T> in, dout, din, dfeat, hat;
};
// x_real, x_fake: batch x x_dim; eps: batch values in [0, 1]; tau: batch x tau_shape (one per pair).
// dparams (nullable) is overwritten with dL_D / d params (the critic's flat buffer).
template <class T>
CriticLoss<T> critic_loss_grad(const ConditionalNet& D, const T* params, const T* x_real, const T* x_fake, const T* eps,
                               const T* tau, int batch, T lambda, T* dparams, CriticData<T>& ws);

// The analytic term for a batch x (batch x x_dim): sq[b] = ||phi(x_b)||^2, grad[b] = d sq[b] / d x_b
// (= 2 J^T phi). The instance of each row is the caller's business (a closure).
template <class T>
using AnalyticFn = std::function<void(const T* x, int batch, T* sq, T* grad)>;

template <class T>
struct GenLoss {
  T adversarial = 0;  // -E D(enc(x~))
  T analytic = 0;     // E ||phi(x~)||^2 (0 without phi)
  T loss = 0;         // w adversarial + beta analytic
};
template <class T>
struct GenScratch {
  std::vector<T> c, dc, dx, ones, sq, grad;
};
template <class T>
struct GenData {
  CondData<T> g, d;
  GenScratch<T> scratch;
};
// The generator's loss of eq. (6), L_G = -w E D(enc(G(z, tau)), tau) + beta E ||phi(G(z, tau))||^2,
// and its gradient: the one loss path of every backend's generator step (the CPU backend runs it;
// a GPU backend is checked against it). The arithmetic, in this order: dc = d sum_b D(c_b) / d c
// (the critic's backward with weights 1), scaled by T(-w / batch); dx = (d enc / d x)^T dc; then
// dx += T(beta / batch) * grad phi; the means in double. z: batch x z_dim; tau: batch x tau_shape,
// or one tau for every row when tau_rows is 1. phi may be empty (no analytic term). dgparams
// (nullable) is overwritten with dL_G / d G's params; G's forward is left in g (the samples:
// g.output()), the critic's in d.
template <class T>
GenLoss<T> generator_loss_grad(const ConditionalNet& G, const T* gparams, const ConditionalNet& D, const T* dparams,
                               const dgcs::nn::CriticInput& enc, const T* z, const T* tau, int tau_rows, int batch, double beta,
                               double adversarial_weight, const AnalyticFn<T>& phi, T* dgparams, CondData<T>& g, CondData<T>& d,
                               GenScratch<T>& ws);
// The same with its own contexts (ws.g, ws.d), one tau per row.
template <class T>
GenLoss<T> generator_loss_grad(const ConditionalNet& G, const T* gparams, const ConditionalNet& D, const T* dparams,
                               const dgcs::nn::CriticInput& enc, const T* z, const T* tau, int batch, double beta,
                               double adversarial_weight, const AnalyticFn<T>& phi, T* dgparams, GenData<T>& ws) {
  return generator_loss_grad(G, gparams, D, dparams, enc, z, tau, batch, batch, beta, adversarial_weight, phi, dgparams, ws.g, ws.d,
                             ws.scratch);
}

// The critic's input form (dgcs/nn/model.h CriticInput), rows of x_dim values: c = enc(x)
// (critic_input_dim values a row), and dx = (d enc / d x)^T dc (overwritten). The identity copies.
template <class T>
void critic_input_forward(const dgcs::nn::CriticInput& enc, int x_dim, const T* x, int batch, T* c);
template <class T>
void critic_input_backward(const dgcs::nn::CriticInput& enc, int x_dim, const T* x, int batch, const T* dc, T* dx);

}  // namespace dgcs::cpu::nn
