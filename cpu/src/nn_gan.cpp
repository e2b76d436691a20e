#include "dgcs/cpu/nn_gan.h"

#include <algorithm>
#include <cmath>

#include "dgcs/cpu/nn_ops.h"
#include "dgcs/error.h"

namespace dgcs::cpu::nn {

using dgcs::nn::Layer;
using dgcs::nn::LayerKind;
using dgcs::nn::numel;

template <class T>
GpResult<T> gradient_penalty(const Net& mlp, const T* params, const T* input, int batch, int dx, T weight, T* dparams, GpData<T>& ws) {
  for (std::size_t i = 0; i < mlp.layers.size(); ++i) {
    const LayerKind k = mlp.layers[i].kind;
    DGCS_CHECK(k == LayerKind::kLinear || k == LayerKind::kLeakyRelu || k == LayerKind::kConv2d || k == LayerKind::kFlatten,
               std::string("gradient_penalty: layers[") + std::to_string(i) + "] is " + dgcs::nn::layer_kind_name(k) +
                   "; the frozen-mask penalty needs a piecewise-linear network (linear, leaky_relu, conv2d, flatten)");
  }
  net_forward(mlp, params, input, batch, ws.net);
  const NetData<T>& d = ws.net;
  DGCS_CHECK(numel(d.shapes.back()) == 1, "gradient_penalty: the network's output must be one score");
  const std::int64_t in = numel(d.shapes[0]);
  DGCS_CHECK(dx >= 1 && dx <= in, "gradient_penalty: dx out of range");

  // delta: the ordinary backward of sum_b D_b; g_b = d D_b / d x_b.
  ws.ones.assign(std::size_t(batch), T(1));
  ws.ginput.resize(std::size_t(batch * in));
  net_backward(mlp, params, ws.ones.data(), ws.net, static_cast<T*>(nullptr), ws.ginput.data());

  // The input tangent xi_0 = [dP/dg, 0] (scaled by weight / batch), and the penalty.
  GpResult<T> r;
  ws.xi.assign(std::size_t(batch * in), T(0));
  for (int b = 0; b < batch; ++b) {
    const T* g = ws.ginput.data() + std::size_t(b) * in;
    T sq = 0;
    for (int j = 0; j < dx; ++j) sq += g[j] * g[j];
    const T norm = std::sqrt(sq);
    r.penalty += (norm - T(1)) * (norm - T(1));
    r.mean_grad_norm += norm;
    if (norm > T(0)) {
      const T s = weight / T(batch) * T(2) * (norm - T(1)) / norm;
      T* xi = ws.xi.data() + std::size_t(b) * in;
      for (int j = 0; j < dx; ++j) xi[j] = s * g[j];
    }
  }
  r.penalty /= T(batch);
  r.mean_grad_norm /= T(batch);
  if (!dparams) return r;

  // Forward through the linearized network (masks of the forward pass, no biases), and per
  // linear layer dW += delta_out xi_in^T: the weight gradient of a backward pass whose input is xi.
  for (std::size_t i = 0; i < mlp.layers.size(); ++i) {
    const Layer& l = mlp.layers[i];
    const std::int64_t n = std::int64_t(d.act[i].size());
    ws.xi_next.resize(d.act[i + 1].size());
    const T* p = params + d.param_offsets[i];
    T* dp = dparams + d.param_offsets[i];
    const T* delta = d.grad[i + 1].data();
    switch (l.kind) {
      case LayerKind::kLinear:
        linear_backward(ws.xi.data(), batch, l.in, l.out, p, delta, static_cast<T*>(nullptr), dp, static_cast<T*>(nullptr));
        linear_forward(ws.xi.data(), batch, l.in, l.out, p, static_cast<const T*>(nullptr), ws.xi_next.data());
        break;
      case LayerKind::kConv2d: {
        Conv2dGeom g;
        g.c = int(d.shapes[i][0]), g.h = int(d.shapes[i][1]), g.w = int(d.shapes[i][2]);
        g.o = l.out, g.k = l.kernel, g.stride = l.stride, g.pad = l.padding;
        conv2d_backward(g, ws.xi.data(), batch, p, delta, static_cast<T*>(nullptr), dp, static_cast<T*>(nullptr));
        conv2d_forward(g, ws.xi.data(), batch, p, static_cast<const T*>(nullptr), ws.xi_next.data());
        break;
      }
      case LayerKind::kLeakyRelu: {
        const T* x = d.act[i].data();
        const T slope = T(l.slope);
        for (std::int64_t k = 0; k < n; ++k) ws.xi_next[std::size_t(k)] = x[k] > T(0) ? ws.xi[std::size_t(k)] : slope * ws.xi[std::size_t(k)];
        break;
      }
      case LayerKind::kFlatten: std::copy(ws.xi.begin(), ws.xi.end(), ws.xi_next.begin()); break;
      default: break;
    }
    std::swap(ws.xi, ws.xi_next);
  }
  return r;
}

template <class T>
CriticLoss<T> critic_loss_grad(const ConditionalNet& D, const T* params, const T* x_real, const T* x_fake, const T* eps,
                               const T* tau, int batch, T lambda, T* dparams, CriticData<T>& ws) {
  DGCS_CHECK(batch >= 1, "critic_loss_grad: batch must be >= 1");
  const std::int64_t pe = dgcs::nn::encoder_param_count(D);
  const std::int64_t np = dgcs::nn::conditional_param_count(D);
  if (dparams) std::fill(dparams, dparams + np, T(0));
  const bool has_enc = !D.encoder.layers.empty();
  const int dx = D.side_dim;
  const int f = int(dgcs::nn::feature_dim(D));
  const int in = dx + f;
  const T* feat = tau;
  if (has_enc) {
    net_forward(D.encoder, params, tau, batch, ws.enc);
    feat = ws.enc.output();
  }
  // One MLP pass over [real; fake] rows, both with the pair's features.
  ws.in.resize(std::size_t(2 * batch) * in);
  concat_forward(x_real, dx, feat, f, batch, ws.in.data());
  concat_forward(x_fake, dx, feat, f, batch, ws.in.data() + std::size_t(batch) * in);
  net_forward(D.mlp, params + pe, ws.in.data(), 2 * batch, ws.mlp);
  const T* out = ws.mlp.output();
  CriticLoss<T> r;
  r.d_real = mean(out, batch);
  r.d_fake = mean(out + batch, batch);
  if (dparams) {
    ws.dout.resize(std::size_t(2 * batch));
    for (int b = 0; b < batch; ++b) ws.dout[std::size_t(b)] = T(-1) / T(batch), ws.dout[std::size_t(batch + b)] = T(1) / T(batch);
    const bool enc_grad = has_enc && pe > 0;
    if (enc_grad) ws.din.resize(std::size_t(2 * batch) * in);
    net_backward(D.mlp, params + pe, ws.dout.data(), ws.mlp, dparams + pe, enc_grad ? ws.din.data() : static_cast<T*>(nullptr));
    if (enc_grad) {
      ws.dfeat.resize(std::size_t(batch) * f);
      for (int b = 0; b < batch; ++b)
        for (int j = 0; j < f; ++j)
          ws.dfeat[std::size_t(b) * f + j] = ws.din[std::size_t(b) * in + dx + j] + ws.din[std::size_t(batch + b) * in + dx + j];
      net_backward(D.encoder, params, ws.dfeat.data(), ws.enc, dparams, static_cast<T*>(nullptr));
    }
  }
  // The penalty at x^ = eps x + (1 - eps) x~ (features fixed: they get no gradient from it).
  ws.hat.resize(std::size_t(batch) * in);
  for (int b = 0; b < batch; ++b) {
    const T e = eps[b];
    T* h = ws.hat.data() + std::size_t(b) * in;
    for (int j = 0; j < dx; ++j) h[j] = e * x_real[std::size_t(b) * dx + j] + (T(1) - e) * x_fake[std::size_t(b) * dx + j];
    for (int j = 0; j < f; ++j) h[dx + j] = feat[std::size_t(b) * f + j];
  }
  const GpResult<T> gp = gradient_penalty(D.mlp, params + pe, ws.hat.data(), batch, dx, lambda, dparams ? dparams + pe : nullptr, ws.gp);
  r.gp = gp.penalty;
  r.grad_norm = gp.mean_grad_norm;
  r.loss = r.d_fake - r.d_real + lambda * r.gp;
  return r;
}

template <class T>
GenLoss<T> generator_loss_grad(const ConditionalNet& G, const T* gparams, const ConditionalNet& D, const T* dparams,
                               const dgcs::nn::CriticInput& enc, const T* z, const T* tau, int tau_rows, int batch, double beta,
                               double adversarial_weight, const AnalyticFn<T>& phi, T* dgparams, CondData<T>& g, CondData<T>& d,
                               GenScratch<T>& ws) {
  DGCS_CHECK(batch >= 1, "generator_loss_grad: batch must be >= 1");
  const int xd = int(dgcs::nn::numel(dgcs::nn::net_shapes(G.mlp).back()));
  const int cd = dgcs::nn::critic_input_dim(enc, xd);
  DGCS_CHECK(D.side_dim == cd, "generator_loss_grad: the critic's input size is not that of the generator's output form");
  DGCS_CHECK(phi || beta == 0.0, "generator_loss_grad: beta > 0 needs an analytic term");
  cond_forward(G, gparams, z, tau, batch, g, tau_rows);
  const T* x = g.output();
  ws.dx.assign(std::size_t(batch) * xd, T(0));
  double adversarial = 0, analytic = 0;
  if (adversarial_weight > 0) {
    const T* c = x;
    if (!enc.identity()) {
      ws.c.resize(std::size_t(batch) * cd);
      critic_input_forward(enc, xd, x, batch, ws.c.data());
      c = ws.c.data();
    }
    cond_forward(D, dparams, c, tau, batch, d, tau_rows);
    double s = 0;
    for (int b = 0; b < batch; ++b) s += d.output()[b];
    adversarial = -s / batch;
    ws.ones.assign(std::size_t(batch), T(1));
    ws.dc.resize(std::size_t(batch) * cd);
    cond_backward(D, dparams, ws.ones.data(), d, static_cast<T*>(nullptr), ws.dc.data());
    const T scale = T(-adversarial_weight / batch);
    for (T& v : ws.dc) v *= scale;
    critic_input_backward(enc, xd, x, batch, ws.dc.data(), ws.dx.data());
  }
  if (phi) {
    ws.sq.assign(std::size_t(batch), T(0));
    ws.grad.assign(std::size_t(batch) * xd, T(0));
    phi(x, batch, ws.sq.data(), ws.grad.data());
    double s = 0;
    for (int b = 0; b < batch; ++b) s += ws.sq[std::size_t(b)];
    analytic = s / batch;
    if (beta > 0) {
      const T scale = T(beta / batch);
      for (std::size_t i = 0; i < ws.dx.size(); ++i) ws.dx[i] += scale * ws.grad[i];
    }
  }
  GenLoss<T> r;
  r.adversarial = T(adversarial);
  r.analytic = T(analytic);
  r.loss = T(adversarial_weight * double(r.adversarial) + beta * double(r.analytic));
  if (dgparams) {
    std::fill(dgparams, dgparams + dgcs::nn::conditional_param_count(G), T(0));
    cond_backward(G, gparams, ws.dx.data(), g, dgparams, static_cast<T*>(nullptr));
  }
  return r;
}

#define DGCS_NN_GAN_INSTANTIATE(T)                                                                                   \
  template GpResult<T> gradient_penalty<T>(const Net&, const T*, const T*, int, int, T, T*, GpData<T>&);            \
  template CriticLoss<T> critic_loss_grad<T>(const ConditionalNet&, const T*, const T*, const T*, const T*, const T*, \
                                             int, T, T*, CriticData<T>&);                                            \
  template GenLoss<T> generator_loss_grad<T>(const ConditionalNet&, const T*, const ConditionalNet&, const T*,        \
                                             const dgcs::nn::CriticInput&, const T*, const T*, int, int, double, double, \
                                             const AnalyticFn<T>&, T*, CondData<T>&, CondData<T>&, GenScratch<T>&);

DGCS_NN_GAN_INSTANTIATE(float)
DGCS_NN_GAN_INSTANTIATE(double)

}  // namespace dgcs::cpu::nn
