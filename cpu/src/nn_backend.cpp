#include "dgcs/cpu/nn_backend.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "dgcs/backend.h"
#include "dgcs/cpu/nn_ops.h"
#include "dgcs/error.h"
#include "dgcs/math/philox.h"

namespace dgcs::cpu {

namespace dnn = dgcs::nn;
using dnn::Stream;

namespace {

struct CpuContext final : dnn::NetContext {
  CpuContext(const dnn::ConditionalNet& n, int batch) : dnn::NetContext(batch), net(&n) {}
  const float* output() const override { return data.output(); }
  const dnn::ConditionalNet* net;
  nn::CondData<float> data;
  bool ready = false;
};

struct CpuWorkspace final : dnn::Workspace {
  nn::CriticData<float> critic;
  nn::GenScratch<float> gen;
};

CpuContext& cpu_context(dnn::NetContext& ctx, const dnn::ConditionalNet& net, const char* op) {
  auto* c = dynamic_cast<CpuContext*>(&ctx);
  DGCS_CHECK(c != nullptr, std::string("CpuNnBackend::") + op + ": the context was not made by the CPU backend");
  DGCS_CHECK(c->net == &net, std::string("CpuNnBackend::") + op + ": the context was made for another network");
  return *c;
}
CpuWorkspace& cpu_workspace(dnn::Workspace& ws, const char* op) {
  auto* w = dynamic_cast<CpuWorkspace*>(&ws);
  DGCS_CHECK(w != nullptr, std::string("CpuNnBackend::") + op + ": the workspace was not made by the CPU backend");
  return *w;
}

std::uint64_t stream_of(dnn::DrawStream s, int k) {
  return s.base + (s.iteration ? std::uint64_t(*s.iteration) * 256u : 0u) + std::uint64_t(k);
}

}  // namespace

void* CpuNnBackend::allocate(std::size_t bytes) {
  void* p = std::aligned_alloc(64, (bytes + 63) / 64 * 64);
  if (!p) throw Error("CpuNnBackend: out of memory (" + std::to_string(bytes) + " bytes)");
  return p;
}
void CpuNnBackend::deallocate(void* p) noexcept { std::free(p); }
void CpuNnBackend::upload(void* dst, const void* src, std::size_t bytes, Stream) { std::memcpy(dst, src, bytes); }
void CpuNnBackend::download(void* dst, const void* src, std::size_t bytes, Stream) { std::memcpy(dst, src, bytes); }
void CpuNnBackend::copy(void* dst, const void* src, std::size_t bytes, Stream) { std::memmove(dst, src, bytes); }
void CpuNnBackend::zero(void* dst, std::size_t bytes, Stream) { std::memset(dst, 0, bytes); }

std::unique_ptr<dnn::NetContext> CpuNnBackend::make_context(const dnn::ConditionalNet& net, int batch) {
  DGCS_CHECK(batch >= 1, "CpuNnBackend::make_context: batch must be >= 1");
  return std::make_unique<CpuContext>(net, batch);
}
std::unique_ptr<dnn::Workspace> CpuNnBackend::make_workspace() { return std::make_unique<CpuWorkspace>(); }

void CpuNnBackend::draw_normal(std::uint64_t seed, dnn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream) {
  const std::uint64_t stream = stream_of(s, k);
  for (std::int64_t i = 0; i < n; ++i) out[i] = float(philox_normal_at(seed, stream, std::uint64_t(first + i)));
}

void CpuNnBackend::draw_uniform(std::uint64_t seed, dnn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream) {
  DGCS_CHECK(first >= 0, "CpuNnBackend::draw_uniform: first < 0");
  const std::uint64_t stream = stream_of(s, k);
  for (std::int64_t i = 0; i < n; ++i) out[i] = float(philox_uniform_at(seed, stream, std::uint64_t(first + i)));
}

void CpuNnBackend::draw_rows(const dnn::DeviceDataset& data, std::uint64_t seed, dnn::DrawStream s, int k, std::int64_t first, int batch,
                             int* rows, int* instance, float* x, float* tau, Stream) {
  DGCS_CHECK(data.n >= 1 && data.n <= 0xffffffffll, "CpuNnBackend::draw_rows: the dataset has no rows (or too many)");
  DGCS_CHECK(first >= 0, "CpuNnBackend::draw_rows: first < 0");
  PhiloxStream pick(seed, stream_of(s, k));
  for (std::int64_t b = 0; b < first; ++b) (void)pick.below(std::uint32_t(data.n));
  for (int b = 0; b < batch; ++b) {
    const int i = int(pick.below(std::uint32_t(data.n)));
    const int inst = data.instance.data()[i];
    if (rows) rows[b] = i;
    if (instance) instance[b] = inst;
    if (x) std::memcpy(x + std::int64_t(b) * data.row_dim, data.rows.data() + std::int64_t(i) * data.row_dim, sizeof(float) * std::size_t(data.row_dim));
    if (tau) std::memcpy(tau + std::int64_t(b) * data.tau_numel, data.tau.data() + std::int64_t(inst) * data.tau_numel, sizeof(float) * std::size_t(data.tau_numel));
  }
}

void CpuNnBackend::advance(std::int64_t* counter, Stream) { ++*counter; }

void CpuNnBackend::forward(const dnn::ConditionalNet& net, const float* params, const float* side, const float* tau, int tau_rows,
                           dnn::NetContext& ctx, dnn::Workspace&, Stream) {
  CpuContext& c = cpu_context(ctx, net, "forward");
  DGCS_CHECK(tau_rows == 1 || tau_rows == c.batch(), "CpuNnBackend::forward: tau_rows must be 1 or the batch");
  nn::cond_forward(net, params, side, tau, c.batch(), c.data, tau_rows);
  c.ready = true;
}

void CpuNnBackend::backward(const dnn::ConditionalNet& net, const float* params, const float* dout, dnn::NetContext& ctx, float* dparams,
                            float* dside, dnn::Workspace&, Stream) {
  CpuContext& c = cpu_context(ctx, net, "backward");
  DGCS_CHECK(c.ready, "CpuNnBackend::backward: no forward pass in the context to go back through");
  if (dparams) std::fill(dparams, dparams + dnn::conditional_param_count(net), 0.f);
  nn::cond_backward(net, params, dout, c.data, dparams, dside);
}

void CpuNnBackend::encode_rows(const dnn::CriticInput& enc, int x_dim, const float* x, int batch, float* c, Stream) {
  nn::critic_input_forward(enc, x_dim, x, batch, c);
}
void CpuNnBackend::encode_rows_backward(const dnn::CriticInput& enc, int x_dim, const float* x, int batch, const float* dc, float* dx,
                                        Stream) {
  nn::critic_input_backward(enc, x_dim, x, batch, dc, dx);
}

void CpuNnBackend::critic_loss_grad(const dnn::ConditionalNet& D, dnn::NetState& state, const float* c_real, const float* c_fake,
                                    const float* eps, const float* tau, int batch, float lambda, dnn::CriticLossValues* values,
                                    dnn::Workspace& ws, Stream) {
  DGCS_CHECK(state.size() == dnn::conditional_param_count(D), "CpuNnBackend::critic_loss_grad: the state does not fit the critic");
  CpuWorkspace& w = cpu_workspace(ws, "critic_loss_grad");
  const nn::CriticLoss<float> l =
      nn::critic_loss_grad(D, state.params.data(), c_real, c_fake, eps, tau, batch, lambda, state.grads.data(), w.critic);
  values->d_real = l.d_real, values->d_fake = l.d_fake, values->gp = l.gp, values->grad_norm = l.grad_norm, values->loss = l.loss;
}

void CpuNnBackend::generator_loss_grad(const dnn::GanModel& m, dnn::NetState& G, const float* dparams, const float* z, const float* tau,
                                       const int* instance, int batch, const dgcs::ProblemBatch* phi, double beta,
                                       double adversarial_weight, dnn::NetContext& gctx, dnn::NetContext& dctx,
                                       dnn::GeneratorLossValues* values, dnn::Workspace& ws, Stream) {
  DGCS_CHECK(G.size() == dnn::conditional_param_count(m.generator), "CpuNnBackend::generator_loss_grad: the state does not fit the generator");
  DGCS_CHECK(phi == nullptr || phi->num_variables() == m.x_dim,
             "CpuNnBackend::generator_loss_grad: the analytic term's problems have " + std::to_string(phi ? phi->num_variables() : 0) +
                 " variables, the generator's x " + std::to_string(m.x_dim));
  CpuContext& g = cpu_context(gctx, m.generator, "generator_loss_grad");
  CpuContext& d = cpu_context(dctx, m.critic, "generator_loss_grad");
  DGCS_CHECK(g.batch() == batch && d.batch() == batch, "CpuNnBackend::generator_loss_grad: the contexts are not of this batch");
  CpuWorkspace& w = cpu_workspace(ws, "generator_loss_grad");
  nn::AnalyticFn<float> fn;
  if (phi) fn = [&](const float* x, int n, float* sq, float* grad) { phi->violation_sq(x, instance, n, sq, grad, nullptr); };
  const nn::GenLoss<float> l = nn::generator_loss_grad(m.generator, G.params.data(), m.critic, dparams, m.critic_input, z, tau, batch,
                                                       batch, beta, adversarial_weight, fn, G.grads.data(), g.data, d.data, w.gen);
  g.ready = d.ready = true;
  values->adversarial = l.adversarial, values->analytic = l.analytic, values->loss = l.loss;
}

void CpuNnBackend::adam_step(const dnn::AdamConfig& config, dnn::NetState& state, Stream) {
  DGCS_CHECK(state.adam_m.size() == state.size() && state.adam_v.size() == state.size() && state.grads.size() == state.size() &&
                 state.adam_step.size() == 1,
             "CpuNnBackend::adam_step: the state's buffers do not match the parameter count");
  const std::int64_t t = ++state.adam_step.data()[0];
  nn::adam_update(config, t, state.size(), state.params.data(), state.grads.data(), state.adam_m.data(), state.adam_v.data());
}

void CpuNnBackend::axpby_columns(int rows, int cols, float a, const float* src, int src_stride, float b, float* dst, int dst_stride,
                                 Stream) {
  DGCS_CHECK(rows >= 0 && cols >= 0 && src_stride >= cols && dst_stride >= cols,
             "axpby_columns: rows, cols >= 0 and strides >= cols needed");
  for (int r = 0; r < rows; ++r) {
    const float* x = src + std::size_t(r) * std::size_t(src_stride);
    float* y = dst + std::size_t(r) * std::size_t(dst_stride);
    if (b == 0.f)
      for (int c = 0; c < cols; ++c) y[c] = a * x[c];
    else
      for (int c = 0; c < cols; ++c) y[c] = a * x[c] + b * y[c];
  }
}

void CpuNnBackend::mean_column(int n, const float* x, int stride, float a, float* out, Stream) {
  DGCS_CHECK(n >= 1 && stride >= 1, "mean_column: n >= 1 and stride >= 1 needed");
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += double(x[std::size_t(i) * std::size_t(stride)]);
  out[0] = float(double(a) * sum / double(n));
}

}  // namespace dgcs::cpu
