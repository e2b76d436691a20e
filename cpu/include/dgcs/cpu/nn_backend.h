// The reference network backend: dgcs::nn::NnBackend (dgcs/nn/nn_backend.h) on the CPU reference
// ops (nn_ops.h, nn_net.h, nn_gan.h). Its memory is host memory, its ops finish before they
// return (streams are ignored), and it is deterministic: the ops use nn_parallel.h's threads
// (set_num_threads; 1 by default) and give the same bits for every thread count.
#pragma once

#include "dgcs/cpu/nn_gan.h"
#include "dgcs/nn/nn_backend.h"

namespace dgcs::cpu {

class CpuNnBackend final : public dgcs::nn::NnBackend {
 public:
  using Stream = dgcs::nn::Stream;
  std::string name() const override { return "cpu"; }

  void* allocate(std::size_t bytes) override;
  void deallocate(void* p) noexcept override;
  void upload(void* dst, const void* host_src, std::size_t bytes, Stream s) override;
  void download(void* host_dst, const void* src, std::size_t bytes, Stream s) override;
  void copy(void* dst, const void* src, std::size_t bytes, Stream s) override;
  void zero(void* dst, std::size_t bytes, Stream s) override;
  void synchronize(Stream) override {}

  std::unique_ptr<dgcs::nn::NetContext> make_context(const dgcs::nn::ConditionalNet& net, int batch) override;
  std::unique_ptr<dgcs::nn::Workspace> make_workspace() override;

  void draw_normal(std::uint64_t seed, dgcs::nn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) override;
  void draw_uniform(std::uint64_t seed, dgcs::nn::DrawStream s, int k, std::int64_t first, std::int64_t n, float* out, Stream st) override;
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
  void axpby_columns(int rows, int cols, float a, const float* src, int src_stride, float b, float* dst, int dst_stride,
                     Stream st) override;
  void mean_column(int n, const float* x, int stride, float a, float* out, Stream st) override;
};

}  // namespace dgcs::cpu
