// The CUDA network backend: dgcs::nn::NnBackend (dgcs/nn/nn_backend.h) on one GPU, checked
// against the CPU reference (dgcs::cpu::CpuNnBackend) by tests/gpu/test_gpu_nn_parity.cpp.
//
// - Memory is device memory (cudaMalloc); every op is queued on a stream and returns at once,
//   except download() and synchronize(). Stream{} (null) means the backend's own stream, a
//   non-blocking stream it creates (stream_handle()): a step can be captured in a CUDA graph on it
//   (dgcs/kernels/nn_graph.h); the legacy default stream cannot be captured.
// - FP32 throughout: cuBLAS SGEMM in CUBLAS_DEFAULT_MATH (no TF32 tensor-op math is enabled), our
//   own kernels for everything else. Convolutions are im2col + one SGEMM over the whole batch
//   (the CPU reference's structure; no algorithm choice, no TF32, deterministic).
// - No allocation and no host synchronization inside the ops of a training step once the
//   contexts and the workspace have seen their sizes: a workspace grows on first use only, and
//   growing while the stream is being captured throws (run one step uncaptured first).
// - The draws are the CPU's, bit for bit: the same Philox code (dgcs/math/philox.h) on the device.
// - One cuBLAS handle per backend: ops on different streams must not run concurrently from
//   several host threads (the handle's stream and workspace are switched per call).
// This header needs no CUDA headers (the implementation is behind a pointer).
#pragma once

#include <memory>
#include <string>

#include "dgcs/nn/nn_backend.h"

namespace dgcs::cuda {

class CudaNnBackend final : public dgcs::nn::NnBackend {
 public:
  using Stream = dgcs::nn::Stream;
  // On the current CUDA device; throws dgcs::Error where there is none.
  CudaNnBackend();
  ~CudaNnBackend() override;
  CudaNnBackend(const CudaNnBackend&) = delete;
  CudaNnBackend& operator=(const CudaNnBackend&) = delete;

  std::string name() const override { return "cuda"; }
  // The backend's own stream (a cudaStream_t): what Stream{} stands for.
  void* stream_handle() const;

  void* allocate(std::size_t bytes) override;
  void deallocate(void* p) noexcept override;
  void upload(void* dst, const void* host_src, std::size_t bytes, Stream s) override;
  void download(void* host_dst, const void* src, std::size_t bytes, Stream s) override;
  void copy(void* dst, const void* src, std::size_t bytes, Stream s) override;
  void zero(void* dst, std::size_t bytes, Stream s) override;
  void synchronize(Stream s) override;

  std::unique_ptr<dgcs::nn::NetContext> make_context(const dgcs::nn::ConditionalNet& net, int batch) override;
  std::unique_ptr<dgcs::nn::Workspace> make_workspace() override;

  void draw_normal(std::uint64_t seed, dgcs::nn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) override;
  void draw_uniform(std::uint64_t seed, dgcs::nn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) override;
  // rows / instance null: the indices go to a scratch buffer of the backend (grown outside capture).
  void draw_rows(const dgcs::nn::DeviceDataset& data, std::uint64_t seed, dgcs::nn::DrawStream s, int k, std::int64_t first, int batch,
                 int* rows, int* instance, float* x, float* tau, Stream st) override;
  void advance(std::int64_t* counter, Stream st) override;

  void forward(const dgcs::nn::ConditionalNet& net, const float* params, const float* side, const float* tau, int tau_rows,
               dgcs::nn::NetContext& ctx, dgcs::nn::Workspace& ws, Stream st) override;
  void backward(const dgcs::nn::ConditionalNet& net, const float* params, const float* dout, dgcs::nn::NetContext& ctx,
                float* dparams, float* dside, dgcs::nn::Workspace& ws, Stream st) override;
  void encode_rows(const dgcs::nn::CriticInput& enc, int x_dim, const float* x, int batch, float* c, Stream st) override;
  void encode_rows_backward(const dgcs::nn::CriticInput& enc, int x_dim, const float* x, int batch, const float* dc, float* dx,
                            Stream st) override;

  void critic_loss_grad(const dgcs::nn::ConditionalNet& D, dgcs::nn::NetState& state, const float* c_real, const float* c_fake,
                        const float* eps, const float* tau, int batch, float lambda, dgcs::nn::CriticLossValues* values,
                        dgcs::nn::Workspace& ws, Stream st) override;
  void generator_loss_grad(const dgcs::nn::GanModel& model, dgcs::nn::NetState& G, const float* dparams, const float* z,
                           const float* tau, const int* instance, int batch, const dgcs::ProblemBatch* phi, double beta,
                           double adversarial_weight, dgcs::nn::NetContext& gctx, dgcs::nn::NetContext& dctx,
                           dgcs::nn::GeneratorLossValues* values, dgcs::nn::Workspace& ws, Stream st) override;
  void adam_step(const dgcs::nn::AdamConfig& config, dgcs::nn::NetState& state, Stream st) override;
  // the factored model's glue ops on the stream (nn_columns.cu): the CPU twin's bits, capturable
  void axpby_columns(int rows, int cols, float a, const float* src, int src_stride, float b, float* dst, int dst_stride,
                     Stream st) override;
  void mean_column(int n, const float* x, int stride, float a, float* out, Stream st) override;

  struct Impl;  // kernels/src/nn_internal.cuh
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dgcs::cuda
