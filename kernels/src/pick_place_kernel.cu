// Batched Pick-and-Place constraint evaluation on the GPU: one thread per sample, running the
// very template the CPU reference runs (pick_place::evaluate with an ArraySink).
#include <cuda_runtime.h>

#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#include "dgcs/problem/pick_place_problem.h"

namespace dgcs::cuda {

namespace {

__global__ void pick_place_kernel(const pick_place::Params<float>* __restrict__ params,  // 1
                                  const float* __restrict__ X,                           // batch x 28
                                  int batch, int m, int nnz,
                                  float* __restrict__ F,                                 // batch x m
                                  float* __restrict__ J) {                               // batch x nnz or null
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= batch) return;
  float x[pick_place::kNumX];
  for (int i = 0; i < pick_place::kNumX; ++i) x[i] = X[size_t(b) * pick_place::kNumX + i];
  pick_place::ArraySink<float> sink{F + size_t(b) * m, J ? J + size_t(b) * nnz : nullptr};
  pick_place::evaluate(*params, x, sink);
}

}  // namespace

void evaluate_pick_place_device(const pick_place::Params<float>* params, const float* X, int batch, int m, int nnz,
                                float* F, float* J, void* stream) {
  DGCS_CHECK(batch >= 0 && m > 0 && nnz > 0, "evaluate_pick_place_device: bad sizes");
  if (batch == 0) return;
  DGCS_CHECK(params && X && F, "evaluate_pick_place_device: null pointer");
  const int threads = 64;  // the per-thread state (two Kinematics) is large: small blocks
  const int blocks = (batch + threads - 1) / threads;
  pick_place_kernel<<<blocks, threads, 0, static_cast<cudaStream_t>(stream)>>>(params, X, batch, m, nnz, F, J);
  DGCS_CUDA_CHECK(cudaGetLastError());
}

bool CudaBackend::supports(const Problem& problem) const {
  return dynamic_cast<const PickPlaceProblem*>(&problem) != nullptr;
}

void CudaBackend::evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const {
  const auto* pp = dynamic_cast<const PickPlaceProblem*>(&problem);
  if (!pp) throw Error("the cuda backend does not support the " + problem.task() + " problem");
  if (batch == 0) return;
  const int m = problem.num_constraints(), nnz = problem.jacobian_nnz();
  DeviceBuffer<pick_place::Params<float>> d_params(1);
  d_params.copy_from_host(&pp->params_float(), 1);
  DeviceBuffer<float> d_X(size_t(batch) * pick_place::kNumX), d_F(size_t(batch) * m);
  DeviceBuffer<float> d_J(J ? size_t(batch) * nnz : 0);
  d_X.copy_from_host(X, d_X.size());
  evaluate_pick_place_device(d_params.data(), d_X.data(), batch, m, nnz, d_F.data(), J ? d_J.data() : nullptr, nullptr);
  DGCS_CUDA_CHECK(cudaDeviceSynchronize());
  d_F.copy_to_host(F, d_F.size());
  if (J) d_J.copy_to_host(J, d_J.size());
}

}  // namespace dgcs::cuda
