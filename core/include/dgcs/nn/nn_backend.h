// The network contract: what a backend (cpu/ the reference, kernels/ CUDA) implements so that the
// training loop (dgcs/nn/gan_trainer.h) and the sampler run on it with no host arithmetic between
// calls. docs/nn.md, "The backend contract", says why each piece is there.
//
// - Memory: every buffer an op reads or writes lives in the backend's memory (host memory on the
//   CPU backend, device memory on CUDA), held by an Array<T> that the backend allocated.
// - State: a network's parameters, gradients and Adam's moments and step count are one NetState,
//   flat buffers in model.h's layout (llm.c's one parameter block), owned by the backend's memory.
// - Contexts: forward() fills a NetContext that backward() consumes (tiny-cuda-nn's context); the
//   caller holds it, so several networks can be in flight at once (the factored model).
// - Streams and workspaces: every op takes a Stream (cudaStream_t on CUDA; ignored on the CPU) and
//   a Workspace (the backend's scratch memory: an arena on CUDA).
// - Random draws: made by the backend from the same Philox streams as the host (dgcs/math/philox.h),
//   so a run is repeatable from its seed on every backend. A draw's stream may depend on a counter
//   in backend memory (the training iteration), so a captured step draws anew each time it runs.
// - Losses: the critic's and the generator's losses of eq. (6) are backend ops writing their
//   values into backend memory; the caller reads them when it wants them.
// Pointers named in the ops are backend memory unless they say "host".
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dgcs/nn/model.h"
#include "dgcs/nn/train_config.h"

namespace dgcs {
class ProblemBatch;  // dgcs/backend.h: the analytic term's problems, prepared on a constraint backend
}

namespace dgcs::nn {

class NnBackend;

// Where an op's work is queued: a cudaStream_t on the CUDA backend (null: the default stream),
// ignored by the CPU backend, whose ops finish before they return.
struct Stream {
  void* handle = nullptr;
};

// A typed buffer in a backend's memory, move-only (tiny-cuda-nn's GPUMemory). Freed by the backend
// that made it, which must outlive it.
template <class T>
class Array {
 public:
  Array() = default;
  Array(NnBackend& backend, std::int64_t n);  // uninitialized
  Array(const Array&) = delete;
  Array& operator=(const Array&) = delete;
  Array(Array&& o) noexcept { swap(o); }
  Array& operator=(Array&& o) noexcept {
    Array t(std::move(o));
    swap(t);
    return *this;
  }
  ~Array();
  T* data() { return p_; }
  const T* data() const { return p_; }
  std::int64_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  NnBackend* backend() const { return be_; }
  void swap(Array& o) noexcept {
    std::swap(be_, o.be_);
    std::swap(p_, o.p_);
    std::swap(n_, o.n_);
  }

 private:
  NnBackend* be_ = nullptr;
  T* p_ = nullptr;
  std::int64_t n_ = 0;
};

// One network's trainable state: parameters, their gradient (written by the loss ops), Adam's two
// moments and its step count t (one value), all in backend memory, in model.h's layout.
struct NetState {
  Array<float> params, grads, adam_m, adam_v;
  Array<std::int64_t> adam_step;
  std::int64_t size() const { return params.size(); }
};

// The activations of one forward pass of one network at one batch size, for its backward pass.
// Made by NnBackend::make_context; reusable for further passes of the same network and batch.
class NetContext {
 public:
  virtual ~NetContext() = default;
  virtual const float* output() const = 0;  // batch x output size, backend memory
  int batch() const { return batch_; }

 protected:
  explicit NetContext(int batch) : batch_(batch) {}

 private:
  int batch_;
};

// Scratch memory of the ops (the losses' intermediate buffers). One per sequence of ops in flight.
class Workspace {
 public:
  virtual ~Workspace() = default;
};

// The Philox stream of a draw: base + 256 * (*iteration) + k with an iteration counter (backend
// memory; the trainer's train_stream(iteration, k)), base + k without one.
struct DrawStream {
  std::uint64_t base = 0;
  const std::int64_t* iteration = nullptr;
};

// A dataset in backend memory, for drawing training batches: rows (rows x row_dim, float32, in
// the form the critic sees), each row's instance, and tau per instance.
struct DeviceDataset {
  Array<float> rows;
  Array<int> instance;
  Array<float> tau;
  std::int64_t n = 0, instances = 0;
  int row_dim = 0;
  std::int64_t tau_numel = 0;  // per instance
};

// The values of the losses of eq. (6), as the ops write them (float32, backend memory).
struct CriticLossValues {
  float d_real = 0, d_fake = 0;  // E D(x), E D(x~)
  float gp = 0;                  // E (||grad_x D(x^)|| - 1)^2
  float grad_norm = 0;           // E ||grad_x D(x^)||
  float loss = 0;                // d_fake - d_real + lambda gp
};
struct GeneratorLossValues {
  float adversarial = 0;  // -E D(G(z))
  float analytic = 0;     // E ||phi(G(z))||^2 (0 without an analytic term)
  float loss = 0;         // w adversarial + beta analytic
};

class NnBackend {
 public:
  virtual ~NnBackend() = default;
  virtual std::string name() const = 0;

  // --- memory
  virtual void* allocate(std::size_t bytes) = 0;
  virtual void deallocate(void* p) noexcept = 0;
  virtual void upload(void* dst, const void* host_src, std::size_t bytes, Stream s) = 0;
  virtual void download(void* host_dst, const void* src, std::size_t bytes, Stream s) = 0;  // synchronous
  virtual void copy(void* dst, const void* src, std::size_t bytes, Stream s) = 0;
  virtual void zero(void* dst, std::size_t bytes, Stream s) = 0;
  virtual void synchronize(Stream s) = 0;

  virtual std::unique_ptr<NetContext> make_context(const ConditionalNet& net, int batch) = 0;
  virtual std::unique_ptr<Workspace> make_workspace() = 0;

  // --- random draws (docs/nn.md, "Random draws"), element i of a draw from stream s of `seed`:
  // normals: PhiloxStream(seed, s).normal() number first + i (one Philox block each);
  // uniforms: its uniform() number first + i.
  // `first` lets replica r of a data-parallel run (data_parallel.h) draw its slice of the whole
  // batch's numbers, so that N replicas of batch B / N draw what one run of batch B draws.
  virtual void draw_normal(std::uint64_t seed, DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) = 0;
  virtual void draw_uniform(std::uint64_t seed, DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) = 0;
  // batch rows drawn uniformly with replacement: picks first .. first + batch - 1 of
  // PhiloxStream(seed, s).below(data.n) in order (the first `first` picks are drawn and dropped:
  // rejection makes pick b depend on those before it), gathered: rows[b], instance[b],
  // x[b] = data.rows[rows[b]], tau[b] = data.tau[instance[b]] (x, tau nullable: not gathered).
  virtual void draw_rows(const DeviceDataset& data, std::uint64_t seed, DrawStream s, int k, std::int64_t first, int batch, int* rows,
                         int* instance, float* x, float* tau, Stream st) = 0;
  // counter[0] += 1.
  virtual void advance(std::int64_t* counter, Stream st) = 0;

  // --- networks
  // output = net([side, encoder(tau)]) into ctx (ctx.batch() rows). tau_rows is batch (one tau per
  // row) or 1 (one tau for every row: the encoder runs once).
  virtual void forward(const ConditionalNet& net, const float* params, const float* side, const float* tau, int tau_rows,
                       NetContext& ctx, Workspace& ws, Stream st) = 0;
  // Through the activations of the last forward into ctx: dparams (nullable) overwritten with
  // d (sum dout . output) / d params, dside (nullable) with its gradient with respect to side.
  virtual void backward(const ConditionalNet& net, const float* params, const float* dout, NetContext& ctx, float* dparams,
                        float* dside, Workspace& ws, Stream st) = 0;
  // The critic's input form of generator output rows (model.h CriticInput): c = enc(x), and the
  // backward dx = (d enc / d x)^T dc (overwritten).
  virtual void encode_rows(const CriticInput& enc, int x_dim, const float* x, int batch, float* c, Stream st) = 0;
  virtual void encode_rows_backward(const CriticInput& enc, int x_dim, const float* x, int batch, const float* dc, float* dx,
                                    Stream st) = 0;

  // --- the losses of eq. (6)
  // The WGAN-GP critic loss at (c_real, c_fake, c^ = eps c_real + (1 - eps) c_fake), rows in the
  // critic's input form; writes *values and D.grads (its exact gradient).
  virtual void critic_loss_grad(const ConditionalNet& D, NetState& state, const float* c_real, const float* c_fake,
                                const float* eps, const float* tau, int batch, float lambda, CriticLossValues* values,
                                Workspace& ws, Stream st) = 0;
  // The generator loss -w E D(enc(G(z, tau))) + beta E ||phi(G(z, tau))||^2 (phi nullable: no
  // analytic term, then beta must be 0); G's forward into gctx, the critic's into dctx (both of
  // batch rows); writes *values and G.grads. instance: the problem of each row, for phi.
  virtual void generator_loss_grad(const GanModel& model, NetState& G, const float* dparams, const float* z, const float* tau,
                                   const int* instance, int batch, const dgcs::ProblemBatch* phi, double beta,
                                   double adversarial_weight, NetContext& gctx, NetContext& dctx, GeneratorLossValues* values,
                                   Workspace& ws, Stream st) = 0;
  // One Adam step on state (its adam_step incremented first, then used for the bias corrections).
  virtual void adam_step(const AdamConfig& config, NetState& state, Stream st) = 0;

  // --- glue of the factored model (docs/factored.md): column blocks of row-major batches.
  // These have host defaults (nn_backend.cpp: download, compute, upload; correct on every backend,
  // synchronous, not capturable); a backend may override them with its own kernels.
  // dst[r * dst_stride + c] = a * src[r * src_stride + c] + b * dst[r * dst_stride + c] for r < rows,
  // c < cols, in float; b == 0: dst is not read (it may hold anything). src and dst must not overlap.
  virtual void axpby_columns(int rows, int cols, float a, const float* src, int src_stride, float b, float* dst, int dst_stride,
                             Stream st);
  // out[0] = a * (sum_i x[i * stride], i < n, summed in double in i order) / n (n >= 1).
  virtual void mean_column(int n, const float* x, int stride, float a, float* out, Stream st);
};

template <class T>
Array<T>::Array(NnBackend& backend, std::int64_t n) : be_(&backend), n_(n) {
  p_ = n > 0 ? static_cast<T*>(backend.allocate(std::size_t(n) * sizeof(T))) : nullptr;
}
template <class T>
Array<T>::~Array() {
  if (be_ && p_) be_->deallocate(p_);
}

// Host <-> backend helpers (synchronous where they return data).
template <class T>
Array<T> to_backend(NnBackend& be, const T* host, std::int64_t n, Stream s = {}) {
  Array<T> a(be, n);
  if (n > 0) be.upload(a.data(), host, std::size_t(n) * sizeof(T), s);
  return a;
}
template <class T>
Array<T> to_backend(NnBackend& be, const std::vector<T>& host, Stream s = {}) {
  return to_backend(be, host.data(), std::int64_t(host.size()), s);
}
template <class T>
std::vector<T> to_host(const Array<T>& a, Stream s = {}) {
  std::vector<T> v(std::size_t(a.size()));
  if (a.size() > 0) a.backend()->download(v.data(), a.data(), v.size() * sizeof(T), s);
  return v;
}
template <class T>
Array<T> zeros(NnBackend& be, std::int64_t n, Stream s = {}) {
  Array<T> a(be, n);
  if (n > 0) be.zero(a.data(), std::size_t(n) * sizeof(T), s);
  return a;
}

// A NetState of n parameters: params from host (n values), gradients and moments 0, t = step.
NetState make_net_state(NnBackend& be, const std::vector<float>& params, Stream s = {});
// Adam's state too (m, v: n values each).
NetState make_net_state(NnBackend& be, const std::vector<float>& params, const AdamState& adam, Stream s = {});
std::vector<float> params_to_host(const NetState& state, Stream s = {});
AdamState adam_to_host(const NetState& state, Stream s = {});

}  // namespace dgcs::nn
