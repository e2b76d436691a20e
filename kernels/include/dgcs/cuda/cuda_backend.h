// The CUDA backend: the constraint functions of pick_place_eval.h, one thread per sample,
// the same source as the CPU reference (host+device templates), float32.
#pragma once

#include "dgcs/backend.h"
#include "dgcs/problem/pick_place_eval.h"

namespace dgcs::cuda {

class CudaBackend final : public Backend {
 public:
  std::string name() const override { return "cuda"; }
  bool supports(const Problem& problem) const override;  // pick-place problems
  // Host pointers: copies X in, F and J out (a convenience and the parity tests' entry).
  void evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const override;
};

// Device pointers, on `stream` (a cudaStream_t; nullptr: the default stream):
// params: 1 (device copy), X: batch x 28, F: batch x m, J: batch x nnz (nullptr: no Jacobian).
void evaluate_pick_place_device(const pick_place::Params<float>* params, const float* X, int batch, int m, int nnz,
                                float* F, float* J, void* stream);

}  // namespace dgcs::cuda
