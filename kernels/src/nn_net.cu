// Running a layer list (dgcs/nn/model.h) on the GPU, and the conditional net's forward/backward
// (encoder on tau, then the MLP on [side, features]): cpu/src/nn_net.cpp's structure, op for op.
#include "nn_internal.cuh"

namespace dgcs::cuda {

using dnn::Layer;
using dnn::LayerKind;

void net_forward(CudaNnBackend::Impl& be, const dnn::Net& net, const float* params, NetBuffers& nb, int rows, CudaWorkspace& ws,
                 cudaStream_t s) {
  DGCS_CHECK(rows >= 1 && rows <= nb.max_rows, "net_forward: " + std::to_string(rows) + " rows, the buffers hold " + std::to_string(nb.max_rows));
  nb.rows = rows;
  for (std::size_t i = 0; i < net.layers.size(); ++i) {
    const Layer& l = net.layers[i];
    const float* x = nb.act[i].data();
    float* y = nb.act[i + 1].data();
    const float* p = params + nb.param_offsets[i];
    const std::int64_t n = std::int64_t(rows) * nb.numel[i];
    switch (l.kind) {
      case LayerKind::kConv2d: {
        const ConvGeom g = conv_geom(l, nb.shapes[i]);
        conv2d_forward(be, s, g, x, rows, p, p + std::int64_t(l.out) * l.in * l.kernel * l.kernel, y, ws);
        break;
      }
      case LayerKind::kLinear: linear_forward(be, s, x, rows, l.in, l.out, p, p + std::int64_t(l.out) * l.in, y); break;
      case LayerKind::kLeakyRelu: leaky_relu_forward(s, x, n, l.slope, y); break;
      case LayerKind::kTanh: tanh_forward(s, x, n, y); break;
      case LayerKind::kFlatten: DGCS_CUDA_CHECK(cudaMemcpyAsync(y, x, sizeof(float) * std::size_t(n), cudaMemcpyDeviceToDevice, s)); break;
      case LayerKind::kLayerNorm: {
        const int f = int(nb.shapes[i][0]);
        layer_norm_forward(s, x, rows, f, p, p + f, l.eps, y);
        break;
      }
      case LayerKind::kHead: head_forward(s, l.head, x, rows, int(nb.shapes[i][0]), y); break;
    }
  }
}

void net_backward(CudaNnBackend::Impl& be, const dnn::Net& net, const float* params, const float* dout, NetBuffers& nb, float* dparams,
                  float* dinput, CudaWorkspace& ws, cudaStream_t s) {
  DGCS_CHECK(nb.rows >= 1, "net_backward: run net_forward first");
  const int rows = nb.rows;
  const std::size_t L = net.layers.size();
  if (nb.grad[L].data() != dout)
    DGCS_CUDA_CHECK(cudaMemcpyAsync(nb.grad[L].data(), dout, sizeof(float) * std::size_t(rows) * std::size_t(nb.numel[L]),
                                    cudaMemcpyDeviceToDevice, s));
  for (std::size_t i = L; i-- > 0;) {
    const Layer& l = net.layers[i];
    float* dx = i > 0 ? nb.grad[i].data() : dinput;
    const float* dy = nb.grad[i + 1].data();
    const float* x = nb.act[i].data();
    const float* p = params + nb.param_offsets[i];
    float* dp = dparams ? dparams + nb.param_offsets[i] : nullptr;
    const std::int64_t n = std::int64_t(rows) * nb.numel[i];
    switch (l.kind) {
      case LayerKind::kConv2d: {
        const ConvGeom g = conv_geom(l, nb.shapes[i]);
        const std::int64_t nw = std::int64_t(l.out) * l.in * l.kernel * l.kernel;
        conv2d_backward(be, s, g, x, rows, p, dy, dx, dp, dp ? dp + nw : nullptr, ws);
        break;
      }
      case LayerKind::kLinear: {
        const std::int64_t nw = std::int64_t(l.out) * l.in;
        linear_backward(be, s, x, rows, l.in, l.out, p, dy, dx, dp, dp ? dp + nw : nullptr, ws);
        break;
      }
      case LayerKind::kLeakyRelu:
        if (dx) leaky_relu_backward(s, x, n, l.slope, dy, dx);
        break;
      case LayerKind::kTanh:
        if (dx) tanh_backward(s, nb.act[i + 1].data(), n, dy, dx);
        break;
      case LayerKind::kFlatten:
        if (dx) DGCS_CUDA_CHECK(cudaMemcpyAsync(dx, dy, sizeof(float) * std::size_t(n), cudaMemcpyDeviceToDevice, s));
        break;
      case LayerKind::kLayerNorm: {
        const int f = int(nb.shapes[i][0]);
        if (dx || dp)
          layer_norm_backward(s, x, rows, f, p, l.eps, dy, dx, dp, dp ? dp + f : nullptr,
                              ws.get(CudaWorkspace::kLnStats, std::size_t(2) * std::size_t(rows), s));
        break;
      }
      case LayerKind::kHead:
        if (dx) head_backward(s, l.head, x, rows, int(nb.shapes[i][0]), dy, dx);
        break;
    }
  }
}

void CudaNnBackend::forward(const dnn::ConditionalNet& net, const float* params, const float* side, const float* tau, int tau_rows,
                            dnn::NetContext& ctx, dnn::Workspace& wsb, Stream st) {
  CudaContext& c = cuda_context(ctx, net, "forward");
  CudaWorkspace& ws = cuda_workspace(wsb, "forward");
  const cudaStream_t s = impl_->resolve(st);
  const int rows = c.batch();
  DGCS_CHECK(tau_rows == 1 || tau_rows == rows, "CudaNnBackend::forward: tau_rows must be 1 or the batch");
  c.tau_rows = tau_rows;
  c.tau = tau;
  const float* feat = tau;
  if (!net.encoder.layers.empty()) ensure_net_buffers(c.enc, net.encoder, tau_rows, false, s, "CudaNnBackend::forward: the encoder's");
  if (c.enc) {
    DGCS_CUDA_CHECK(cudaMemcpyAsync(c.enc->act[0].data(), tau, sizeof(float) * std::size_t(tau_rows) * std::size_t(c.enc->numel[0]),
                                    cudaMemcpyDeviceToDevice, s));
    net_forward(*impl_, net.encoder, params, *c.enc, tau_rows, ws, s);
    feat = c.enc->output();
  }
  concat_rows(s, side, net.side_dim, feat, c.feat_dim, rows, tau_rows != rows, c.mlp->act[0].data());
  net_forward(*impl_, net.mlp, params + dnn::encoder_param_count(net), *c.mlp, rows, ws, s);
  c.ready = true;
}

void CudaNnBackend::backward(const dnn::ConditionalNet& net, const float* params, const float* dout, dnn::NetContext& ctx, float* dparams,
                             float* dside, dnn::Workspace& wsb, Stream st) {
  CudaContext& c = cuda_context(ctx, net, "backward");
  CudaWorkspace& ws = cuda_workspace(wsb, "backward");
  DGCS_CHECK(c.ready, "CudaNnBackend::backward: no forward pass in the context to go back through");
  const cudaStream_t s = impl_->resolve(st);
  const int rows = c.batch();
  const std::int64_t pe = dnn::encoder_param_count(net);
  if (dparams) DGCS_CUDA_CHECK(cudaMemsetAsync(dparams, 0, sizeof(float) * std::size_t(dnn::conditional_param_count(net)), s));
  const bool enc = dparams && c.enc && pe > 0;
  const bool need_din = dside || enc;
  net_backward(*impl_, net.mlp, params + pe, dout, *c.mlp, dparams ? dparams + pe : nullptr, need_din ? c.din.data() : nullptr, ws, s);
  if (!need_din) return;
  split_rows(s, c.din.data(), net.side_dim, c.feat_dim, rows, dside, enc ? c.dfeat.data() : nullptr);
  if (!enc) return;
  if (c.tau_rows != rows) column_sums(s, c.dfeat.data(), rows, c.feat_dim, c.dfeat.data(), false);  // the shared features' gradient
  net_backward(*impl_, net.encoder, params, c.dfeat.data(), *c.enc, dparams, nullptr, ws, s);
}

}  // namespace dgcs::cuda
