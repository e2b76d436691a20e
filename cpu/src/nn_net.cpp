#include "dgcs/cpu/nn_net.h"

#include <algorithm>

#include "dgcs/cpu/nn_ops.h"
#include "dgcs/error.h"

namespace dgcs::cpu::nn {

using dgcs::nn::Layer;
using dgcs::nn::LayerKind;
using dgcs::nn::numel;

namespace {

Conv2dGeom geom(const Layer& l, const dgcs::nn::Shape& in) {
  Conv2dGeom g;
  g.c = int(in[0]), g.h = int(in[1]), g.w = int(in[2]);
  g.o = l.out, g.k = l.kernel, g.stride = l.stride, g.pad = l.padding;
  return g;
}

template <class T>
void prepare(const Net& net, int batch, NetData<T>& d) {
  d.shapes = dgcs::nn::net_shapes(net);
  d.param_offsets = dgcs::nn::layer_param_offsets(net);
  d.act.resize(d.shapes.size());
  d.grad.resize(d.shapes.size());
  for (std::size_t i = 0; i < d.shapes.size(); ++i) d.act[i].resize(std::size_t(batch * numel(d.shapes[i])));
  d.batch = batch;
}

}  // namespace

template <class T>
void net_forward(const Net& net, const T* params, const T* input, int batch, NetData<T>& d) {
  DGCS_CHECK(batch >= 1, "net_forward: batch must be >= 1");
  prepare(net, batch, d);
  std::copy(input, input + d.act[0].size(), d.act[0].begin());
  for (std::size_t i = 0; i < net.layers.size(); ++i) {
    const Layer& l = net.layers[i];
    const T* x = d.act[i].data();
    T* y = d.act[i + 1].data();
    const T* p = params + d.param_offsets[i];
    const std::int64_t n = std::int64_t(d.act[i].size());
    switch (l.kind) {
      case LayerKind::kConv2d: {
        const Conv2dGeom g = geom(l, d.shapes[i]);
        conv2d_forward(g, x, batch, p, p + std::int64_t(l.out) * l.in * l.kernel * l.kernel, y);
        break;
      }
      case LayerKind::kLinear: linear_forward(x, batch, l.in, l.out, p, p + std::int64_t(l.out) * l.in, y); break;
      case LayerKind::kLeakyRelu: leaky_relu_forward(x, n, T(l.slope), y); break;
      case LayerKind::kTanh: tanh_forward(x, n, y); break;
      case LayerKind::kFlatten: std::copy(x, x + n, y); break;
      case LayerKind::kLayerNorm: {
        const int f = int(d.shapes[i][0]);
        layer_norm_forward(x, batch, f, p, p + f, T(l.eps), y);
        break;
      }
      case LayerKind::kHead: head_forward(l.head, x, batch, int(d.shapes[i][0]), y); break;
    }
  }
}

template <class T>
void net_backward(const Net& net, const T* params, const T* dout, NetData<T>& d, T* dparams, T* dinput) {
  DGCS_CHECK(d.batch >= 1 && d.act.size() == net.layers.size() + 1, "net_backward: run net_forward first");
  const int batch = d.batch;
  const std::size_t L = net.layers.size();
  d.grad[L].assign(dout, dout + d.act[L].size());
  for (std::size_t i = L; i-- > 0;) {
    const Layer& l = net.layers[i];
    const bool need_dx = i > 0 || dinput != nullptr;
    if (need_dx) d.grad[i].resize(d.act[i].size());
    T* dx = need_dx ? d.grad[i].data() : nullptr;
    const T* dy = d.grad[i + 1].data();
    const T* x = d.act[i].data();
    const T* p = params + d.param_offsets[i];
    T* dp = dparams ? dparams + d.param_offsets[i] : nullptr;
    const std::int64_t n = std::int64_t(d.act[i].size());
    switch (l.kind) {
      case LayerKind::kConv2d: {
        const Conv2dGeom g = geom(l, d.shapes[i]);
        const std::int64_t nw = std::int64_t(l.out) * l.in * l.kernel * l.kernel;
        conv2d_backward(g, x, batch, p, dy, dx, dp, dp ? dp + nw : nullptr);
        break;
      }
      case LayerKind::kLinear: {
        const std::int64_t nw = std::int64_t(l.out) * l.in;
        linear_backward(x, batch, l.in, l.out, p, dy, dx, dp, dp ? dp + nw : nullptr);
        break;
      }
      case LayerKind::kLeakyRelu:
        if (dx) leaky_relu_backward(x, n, T(l.slope), dy, dx);
        break;
      case LayerKind::kTanh:
        if (dx) tanh_backward(d.act[i + 1].data(), n, dy, dx);
        break;
      case LayerKind::kFlatten:
        if (dx) std::copy(dy, dy + n, dx);
        break;
      case LayerKind::kLayerNorm: {
        const int f = int(d.shapes[i][0]);
        layer_norm_backward(x, batch, f, p, T(l.eps), dy, dx, dp, dp ? dp + f : nullptr);
        break;
      }
      case LayerKind::kHead:
        if (dx) head_backward(l.head, x, batch, int(d.shapes[i][0]), dy, dx);
        break;
    }
  }
  if (dinput) std::copy(d.grad[0].begin(), d.grad[0].end(), dinput);
}

template <class T>
const T* CondData<T>::features() const {
  return enc.act.empty() ? tau : enc.output();
}

template <class T>
void cond_forward(const ConditionalNet& net, const T* params, const T* side, const T* tau, int batch, CondData<T>& d, int tau_rows) {
  DGCS_CHECK(batch >= 1, "cond_forward: batch must be >= 1");
  if (tau_rows <= 0) tau_rows = batch;
  DGCS_CHECK(tau_rows == batch || tau_rows == 1, "cond_forward: tau_rows must be 1 or the batch");
  d.batch = batch;
  d.tau_rows = tau_rows;
  d.tau = tau;
  const T* feat = tau;
  if (!net.encoder.layers.empty()) {
    net_forward(net.encoder, params, tau, tau_rows, d.enc);
    feat = d.enc.output();
  } else {
    d.enc = NetData<T>();
  }
  const int f = int(dgcs::nn::numel(net.encoder.layers.empty() ? net.encoder.input : d.enc.shapes.back()));
  if (tau_rows != batch) {  // one tau for every row: its features repeated
    d.shared_feat.resize(std::size_t(batch) * f);
    for (int b = 0; b < batch; ++b) std::copy(feat, feat + f, d.shared_feat.begin() + std::int64_t(b) * f);
    feat = d.shared_feat.data();
  }
  std::vector<T> in(std::size_t(batch) * (net.side_dim + f));
  concat_forward(side, net.side_dim, feat, f, batch, in.data());
  net_forward(net.mlp, params + dgcs::nn::encoder_param_count(net), in.data(), batch, d.mlp);
}

template <class T>
void cond_backward(const ConditionalNet& net, const T* params, const T* dout, CondData<T>& d, T* dparams, T* dside) {
  const std::int64_t pe = dgcs::nn::encoder_param_count(net);
  const bool enc = dparams && !net.encoder.layers.empty() && pe > 0;
  const bool need_din = dside || enc;
  const int batch = d.batch;
  const int in = int(d.mlp.shapes[0][0]);
  const int f = in - net.side_dim;
  if (need_din) d.din.resize(std::size_t(batch) * in);
  net_backward(net.mlp, params + pe, dout, d.mlp, dparams ? dparams + pe : nullptr, need_din ? d.din.data() : nullptr);
  if (!need_din) return;
  d.dfeat.resize(std::size_t(batch) * f);
  concat_backward(d.din.data(), net.side_dim, f, batch, dside, d.dfeat.data());
  if (!enc) return;
  if (d.tau_rows != batch) {  // the shared features' gradient: the sum over the rows
    for (int b = 1; b < batch; ++b)
      for (int j = 0; j < f; ++j) d.dfeat[std::size_t(j)] += d.dfeat[std::size_t(b) * f + j];
  }
  net_backward(net.encoder, params, d.dfeat.data(), d.enc, dparams, static_cast<T*>(nullptr));
}

#define DGCS_NN_NET_INSTANTIATE(T)                                                                       \
  template void net_forward<T>(const Net&, const T*, const T*, int, NetData<T>&);                         \
  template void net_backward<T>(const Net&, const T*, const T*, NetData<T>&, T*, T*);                     \
  template struct CondData<T>;                                                                             \
  template void cond_forward<T>(const ConditionalNet&, const T*, const T*, const T*, int, CondData<T>&, int);  \
  template void cond_backward<T>(const ConditionalNet&, const T*, const T*, CondData<T>&, T*, T*);

DGCS_NN_NET_INSTANTIATE(float)
DGCS_NN_NET_INSTANTIATE(double)

}  // namespace dgcs::cpu::nn
