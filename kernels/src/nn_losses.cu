// The losses of eq. (6) on the GPU with their exact gradients: cpu/src/nn_gan.cpp's arithmetic,
// op for op (docs/nn.md derives them).
// Critic: one MLP pass over [real; fake] rows (2 batch rows), the backward with weights -1/B, +1/B
// (the encoder gets the sum of both halves' feature gradients); then the penalty at
// x^ = eps x + (1 - eps) x~ (features fixed): the ordinary backward of sum_b D(x^_b) gives
// delta_l and g = grad_x D; the frozen-mask forward of the tangent xi_0 = [lambda/B 2 (|g|-1) g/|g|, 0]
// through the linearized MLP gives xi_l, and dW_l += delta_l xi_{l-1}^T (no bias, no encoder term).
// Generator: G forward, the critic's backward at G's rows (weights 1) scaled by -w/B, the input
// form's backward, + beta/B grad phi (the ProblemBatch, on our stream), then G's backward.
// Loss values: sums in double over the batch, written by one block into the caller's struct.
#include "dgcs/backend.h"
#include "nn_internal.cuh"

namespace dgcs::cuda {
namespace {

constexpr int kReduceThreads = 256;

// The sum of x[0..n) in double by one block, in a fixed order (deterministic).
__device__ double block_sum(const float* x, int n) {
  __shared__ double sh[kReduceThreads];
  double s = 0;
  for (int i = threadIdx.x; i < n; i += blockDim.x) s += double(x[i]);
  sh[threadIdx.x] = s;
  __syncthreads();
  for (int w = blockDim.x / 2; w > 0; w >>= 1) {
    if (threadIdx.x < w) sh[threadIdx.x] += sh[threadIdx.x + w];
    __syncthreads();
  }
  const double r = sh[0];
  __syncthreads();
  return r;
}

__global__ void critic_dout_kernel(float* dout /* 2 batch */, int batch) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < 2 * batch) dout[i] = i < batch ? -1.f / float(batch) : 1.f / float(batch);
}

// dfeat[b][j] = din[b][dx + j] + din[batch + b][dx + j].
__global__ void feat_grad_kernel(const float* din /* 2 batch x in */, int batch, int dx, int f, float* dfeat /* batch x f */) {
  const std::int64_t total = std::int64_t(batch) * f;
  const int in = dx + f;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t b = t / f;
    const int j = int(t - b * f);
    dfeat[t] = din[b * in + dx + j] + din[(batch + b) * in + dx + j];
  }
}

// hat[b] = [eps_b x_real[b] + (1 - eps_b) x_fake[b], feat[b]].
__global__ void hat_kernel(const float* xr, const float* xf, const float* eps, const float* feat, int batch, int dx, int f, float* hat) {
  const int in = dx + f;
  const std::int64_t total = std::int64_t(batch) * in;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t b = t / in;
    const int j = int(t - b * in);
    if (j < dx) {
      const float e = eps[b];
      hat[t] = e * xr[b * dx + j] + (1.f - e) * xf[b * dx + j];
    } else {
      hat[t] = feat[b * f + (j - dx)];
    }
  }
}

// A warp per row: |g_b| over the first dx inputs, the row's penalty and norm, and the tangent
// xi_0[b] = [weight/B 2 (|g| - 1) / |g| g, 0] (0 where g = 0).
__global__ void penalty_kernel(const float* ginput /* batch x in */, int batch, int in, int dx, float weight, float* pen /* batch */,
                               float* nrm /* batch */, float* xi /* batch x in */) {
  const int b = blockIdx.x * (blockDim.x / 32) + threadIdx.x / 32, lane = threadIdx.x % 32;
  if (b >= batch) return;
  const float* g = ginput + std::int64_t(b) * in;
  float sq = 0.f;
  for (int j = lane; j < dx; j += 32) sq += g[j] * g[j];
  for (int o = 16; o > 0; o >>= 1) sq += __shfl_xor_sync(0xffffffffu, sq, o);
  const float norm = sqrtf(sq);
  if (lane == 0) pen[b] = (norm - 1.f) * (norm - 1.f), nrm[b] = norm;
  const float s = norm > 0.f ? weight / float(batch) * 2.f * (norm - 1.f) / norm : 0.f;
  float* x = xi + std::int64_t(b) * in;
  for (int j = lane; j < in; j += 32) x[j] = j < dx && norm > 0.f ? s * g[j] : 0.f;
}

__global__ void critic_values_kernel(const float* out /* 2 batch */, const float* pen, const float* nrm, int batch, float lambda,
                                     dnn::CriticLossValues* v) {
  const double dr = block_sum(out, batch), df = block_sum(out + batch, batch), gp = block_sum(pen, batch), gn = block_sum(nrm, batch);
  if (threadIdx.x == 0) {
    dnn::CriticLossValues r;
    r.d_real = float(dr / batch);
    r.d_fake = float(df / batch);
    r.gp = float(gp / batch);
    r.grad_norm = float(gn / batch);
    r.loss = r.d_fake - r.d_real + lambda * r.gp;
    *v = r;
  }
}

__global__ void generator_values_kernel(const float* dout /* batch, nullable */, const float* sq /* batch, nullable */, int batch,
                                        double w, double beta, dnn::GeneratorLossValues* v) {
  const double a = dout ? -block_sum(dout, batch) / batch : 0.0;
  const double s = sq ? block_sum(sq, batch) / batch : 0.0;
  if (threadIdx.x == 0) {
    dnn::GeneratorLossValues r;
    r.adversarial = float(a);
    r.analytic = float(s);
    r.loss = float(w * double(r.adversarial) + beta * double(r.analytic));
    *v = r;
  }
}

constexpr unsigned kMaxGrid = 65535u * 8u;
unsigned eg(std::int64_t n) { return std::min<unsigned>(grid_for(n), kMaxGrid); }

}  // namespace

void CudaNnBackend::critic_loss_grad(const dnn::ConditionalNet& D, dnn::NetState& state, const float* c_real, const float* c_fake,
                                     const float* eps, const float* tau, int batch, float lambda, dnn::CriticLossValues* values,
                                     dnn::Workspace& wsb, Stream st) {
  DGCS_CHECK(batch >= 1, "CudaNnBackend::critic_loss_grad: batch must be >= 1");
  DGCS_CHECK(state.size() == dnn::conditional_param_count(D), "CudaNnBackend::critic_loss_grad: the state does not fit the critic");
  for (std::size_t i = 0; i < D.mlp.layers.size(); ++i) {
    const dnn::LayerKind k = D.mlp.layers[i].kind;
    DGCS_CHECK(k == dnn::LayerKind::kLinear || k == dnn::LayerKind::kLeakyRelu || k == dnn::LayerKind::kConv2d || k == dnn::LayerKind::kFlatten,
               std::string("CudaNnBackend::critic_loss_grad: mlp.layers[") + std::to_string(i) + "] is " + dnn::layer_kind_name(k) +
                   "; the frozen-mask penalty needs a piecewise-linear network (linear, leaky_relu, conv2d, flatten)");
  }
  CudaWorkspace& ws = cuda_workspace(wsb, "critic_loss_grad");
  Impl& be = *impl_;
  const cudaStream_t s = be.resolve(st);
  const float* params = state.params.data();
  float* grads = state.grads.data();
  const std::int64_t pe = dnn::encoder_param_count(D), np = dnn::conditional_param_count(D);
  DGCS_CUDA_CHECK(cudaMemsetAsync(grads, 0, sizeof(float) * std::size_t(np), s));
  const bool has_enc = !D.encoder.layers.empty();
  const int dx = D.side_dim, f = int(dnn::feature_dim(D)), in = dx + f;

  const float* feat = tau;
  NetBuffers* enc = nullptr;
  if (has_enc) {
    enc = &ws.buffers(ws.crit_enc, D.encoder, batch, false, s);
    DGCS_CUDA_CHECK(cudaMemcpyAsync(enc->act[0].data(), tau, sizeof(float) * std::size_t(batch) * std::size_t(enc->numel[0]),
                                    cudaMemcpyDeviceToDevice, s));
    net_forward(be, D.encoder, params, *enc, batch, ws, s);
    feat = enc->output();
  }
  NetBuffers& mlp = ws.buffers(ws.crit_mlp, D.mlp, 2 * batch, false, s);
  DGCS_CHECK(mlp.numel.back() == 1, "CudaNnBackend::critic_loss_grad: the critic's output must be one score");
  concat_rows(s, c_real, dx, feat, f, batch, false, mlp.act[0].data());
  concat_rows(s, c_fake, dx, feat, f, batch, false, mlp.act[0].data() + std::int64_t(batch) * in);
  net_forward(be, D.mlp, params + pe, mlp, 2 * batch, ws, s);

  float* dout = ws.get(CudaWorkspace::kDout, std::size_t(2) * batch, s);
  critic_dout_kernel<<<grid_for(2 * batch), kThreads, 0, s>>>(dout, batch);
  DGCS_CUDA_LAUNCH_CHECK("critic_dout_kernel");
  const bool enc_grad = has_enc && pe > 0;
  float* din = enc_grad ? ws.get(CudaWorkspace::kDin, std::size_t(2) * batch * in, s) : nullptr;
  net_backward(be, D.mlp, params + pe, dout, mlp, grads + pe, din, ws, s);
  if (enc_grad) {
    float* dfeat = ws.get(CudaWorkspace::kDfeat, std::size_t(batch) * f, s);
    feat_grad_kernel<<<eg(std::int64_t(batch) * f), kThreads, 0, s>>>(din, batch, dx, f, dfeat);
    DGCS_CUDA_LAUNCH_CHECK("feat_grad_kernel");
    net_backward(be, D.encoder, params, dfeat, *enc, grads, nullptr, ws, s);
  }

  // The penalty at x^ (features fixed).
  NetBuffers& gp = ws.buffers(ws.gp_mlp, D.mlp, batch, false, s);
  hat_kernel<<<eg(std::int64_t(batch) * in), kThreads, 0, s>>>(c_real, c_fake, eps, feat, batch, dx, f, gp.act[0].data());
  DGCS_CUDA_LAUNCH_CHECK("hat_kernel");
  net_forward(be, D.mlp, params + pe, gp, batch, ws, s);
  std::int64_t widest = 0;
  for (std::int64_t n : gp.numel) widest = std::max(widest, n);
  float* ginput = ws.get(CudaWorkspace::kIn, std::size_t(batch) * in, s);
  net_backward(be, D.mlp, params + pe, ws.ones(std::size_t(batch), s), gp, nullptr, ginput, ws, s);
  float* pen = ws.get(CudaWorkspace::kRowA, std::size_t(batch), s);
  float* nrm = ws.get(CudaWorkspace::kRowB, std::size_t(batch), s);
  float* xi = ws.get(CudaWorkspace::kXi, std::size_t(batch) * widest, s);
  float* xi_next = ws.get(CudaWorkspace::kXiNext, std::size_t(batch) * widest, s);
  penalty_kernel<<<(batch + 7) / 8, 256, 0, s>>>(ginput, batch, in, dx, lambda, pen, nrm, xi);
  DGCS_CUDA_LAUNCH_CHECK("penalty_kernel");
  critic_values_kernel<<<1, kReduceThreads, 0, s>>>(mlp.output(), pen, nrm, batch, lambda, values);
  DGCS_CUDA_LAUNCH_CHECK("critic_values_kernel");

  // The frozen-mask forward of xi; per weight layer dW += delta_out xi_in^T.
  for (std::size_t i = 0; i < D.mlp.layers.size(); ++i) {
    const dnn::Layer& l = D.mlp.layers[i];
    const float* p = params + pe + gp.param_offsets[i];
    float* dp = grads + pe + gp.param_offsets[i];
    const float* delta = gp.grad[i + 1].data();
    const std::int64_t n = std::int64_t(batch) * gp.numel[i];
    switch (l.kind) {
      case dnn::LayerKind::kLinear:
        linear_backward(be, s, xi, batch, l.in, l.out, p, delta, nullptr, dp, nullptr, ws);
        linear_forward(be, s, xi, batch, l.in, l.out, p, nullptr, xi_next);
        break;
      case dnn::LayerKind::kConv2d: {
        const ConvGeom g = conv_geom(l, gp.shapes[i]);
        conv2d_backward(be, s, g, xi, batch, p, delta, nullptr, dp, nullptr, ws);
        conv2d_forward(be, s, g, xi, batch, p, nullptr, xi_next, ws);
        break;
      }
      case dnn::LayerKind::kLeakyRelu: leaky_relu_backward(s, gp.act[i].data(), n, l.slope, xi, xi_next); break;
      case dnn::LayerKind::kFlatten:
        DGCS_CUDA_CHECK(cudaMemcpyAsync(xi_next, xi, sizeof(float) * std::size_t(n), cudaMemcpyDeviceToDevice, s));
        break;
      default: break;
    }
    std::swap(xi, xi_next);
  }
}

void CudaNnBackend::generator_loss_grad(const dnn::GanModel& m, dnn::NetState& G, const float* dparams, const float* z, const float* tau,
                                        const int* instance, int batch, const dgcs::ProblemBatch* phi, double beta,
                                        double adversarial_weight, dnn::NetContext& gctx, dnn::NetContext& dctx,
                                        dnn::GeneratorLossValues* values, dnn::Workspace& wsb, Stream st) {
  DGCS_CHECK(batch >= 1, "CudaNnBackend::generator_loss_grad: batch must be >= 1");
  DGCS_CHECK(G.size() == dnn::conditional_param_count(m.generator), "CudaNnBackend::generator_loss_grad: the state does not fit the generator");
  DGCS_CHECK(phi == nullptr || phi->num_variables() == m.x_dim,
             "CudaNnBackend::generator_loss_grad: the analytic term's problems have " + std::to_string(phi ? phi->num_variables() : 0) +
                 " variables, the generator's x " + std::to_string(m.x_dim));
  DGCS_CHECK(phi || beta == 0.0, "CudaNnBackend::generator_loss_grad: beta > 0 needs an analytic term");
  CudaContext& g = cuda_context(gctx, m.generator, "generator_loss_grad");
  CudaContext& d = cuda_context(dctx, m.critic, "generator_loss_grad");
  DGCS_CHECK(g.batch() == batch && d.batch() == batch, "CudaNnBackend::generator_loss_grad: the contexts are not of this batch");
  CudaWorkspace& ws = cuda_workspace(wsb, "generator_loss_grad");
  const cudaStream_t s = impl_->resolve(st);
  const int xd = int(dnn::numel(g.mlp->shapes.back()));
  const int cd = dnn::critic_input_dim(m.critic_input, xd);
  DGCS_CHECK(m.critic.side_dim == cd, "CudaNnBackend::generator_loss_grad: the critic's input size is not that of the generator's output form");

  forward(m.generator, G.params.data(), z, tau, batch, gctx, wsb, st);
  const float* x = g.output();
  float* dx = ws.get(CudaWorkspace::kDx, std::size_t(batch) * xd, s);
  DGCS_CUDA_CHECK(cudaMemsetAsync(dx, 0, sizeof(float) * std::size_t(batch) * xd, s));
  const float* dout = nullptr;
  if (adversarial_weight > 0) {
    const float* c = x;
    if (!m.critic_input.identity()) {
      float* cc = ws.get(CudaWorkspace::kC, std::size_t(batch) * cd, s);
      critic_input_forward(s, m.critic_input, xd, x, batch, cc);
      c = cc;
    }
    forward(m.critic, dparams, c, tau, batch, dctx, wsb, st);
    dout = d.output();
    float* dc = ws.get(CudaWorkspace::kDc, std::size_t(batch) * cd, s);
    backward(m.critic, dparams, ws.ones(std::size_t(batch), s), dctx, nullptr, dc, wsb, st);
    scale(s, dc, std::int64_t(batch) * cd, float(-adversarial_weight / batch));
    critic_input_backward(s, m.critic_input, xd, x, batch, dc, dx);
  }
  float* sq = nullptr;
  if (phi) {
    sq = ws.get(CudaWorkspace::kSq, std::size_t(batch), s);
    float* grad = ws.get(CudaWorkspace::kGrad, std::size_t(batch) * xd, s);
    DGCS_CUDA_CHECK(cudaMemsetAsync(sq, 0, sizeof(float) * std::size_t(batch), s));
    DGCS_CUDA_CHECK(cudaMemsetAsync(grad, 0, sizeof(float) * std::size_t(batch) * xd, s));
    phi->violation_sq(x, instance, batch, sq, grad, s);
    if (beta > 0) axpy(s, dx, grad, std::int64_t(batch) * xd, float(beta / batch));
  }
  generator_values_kernel<<<1, kReduceThreads, 0, s>>>(dout, sq, batch, adversarial_weight, beta, values);
  DGCS_CUDA_LAUNCH_CHECK("generator_values_kernel");
  backward(m.generator, G.params.data(), dx, gctx, G.grads.data(), nullptr, wsb, st);
}

}  // namespace dgcs::cuda
