// Adam on the GPU (torch's form, dgcs/nn/train_config.h): the step count lives in device memory
// (NetState::adam_step), incremented by a one-thread kernel, then read by the update kernel for
// the bias corrections (in double, as the CPU). The per-element update is the CPU's expression
// with every float operation rounded as written (no fused multiply-adds): the same bits as
// cpu::nn::adam_update wherever the device's pow() rounds as the host's.
#include "nn_internal.cuh"

namespace dgcs::cuda {
namespace {

__global__ void adam_increment_kernel(std::int64_t* step) { step[0] += 1; }

__global__ void adam_update_kernel(double lr, double beta1, double beta2, double eps_d, const std::int64_t* step, std::int64_t n,
                                   float* p, const float* g, float* m, float* v) {
  const double t = double(step[0]);
  const double bc1 = 1.0 - pow(beta1, t), bc2 = 1.0 - pow(beta2, t);
  const float b1 = float(beta1), b2 = float(beta2), eps = float(eps_d);
  const float step_size = float(lr / bc1), rbc2 = float(1.0 / sqrt(bc2));
  const float one_b1 = __fsub_rn(1.f, b1), one_b2 = __fsub_rn(1.f, b2);
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x) {
    const float gi = g[i];
    const float mi = __fadd_rn(__fmul_rn(b1, m[i]), __fmul_rn(one_b1, gi));
    const float vi = __fadd_rn(__fmul_rn(b2, v[i]), __fmul_rn(__fmul_rn(one_b2, gi), gi));
    m[i] = mi;
    v[i] = vi;
    const float den = __fadd_rn(__fmul_rn(__fsqrt_rn(vi), rbc2), eps);
    p[i] = __fsub_rn(p[i], __fdiv_rn(__fmul_rn(step_size, mi), den));
  }
}

}  // namespace

void CudaNnBackend::adam_step(const dnn::AdamConfig& c, dnn::NetState& state, Stream st) {
  DGCS_CHECK(state.adam_m.size() == state.size() && state.adam_v.size() == state.size() && state.grads.size() == state.size() &&
                 state.adam_step.size() == 1,
             "CudaNnBackend::adam_step: the state's buffers do not match the parameter count");
  const cudaStream_t s = impl_->resolve(st);
  adam_increment_kernel<<<1, 1, 0, s>>>(state.adam_step.data());
  DGCS_CUDA_LAUNCH_CHECK("adam_increment_kernel");
  const std::int64_t n = state.size();
  if (n == 0) return;
  adam_update_kernel<<<std::min<unsigned>(grid_for(n), 65535u * 8u), kThreads, 0, s>>>(c.lr, c.beta1, c.beta2, c.eps, state.adam_step.data(),
                                                                                      n, state.params.data(), state.grads.data(),
                                                                                      state.adam_m.data(), state.adam_v.data());
  DGCS_CUDA_LAUNCH_CHECK("adam_update_kernel");
}

}  // namespace dgcs::cuda
