// The CUDA backend: the constraint functions of the three tasks (pick_place_eval.h,
// handover_eval.h, assembly_eval.h), one thread per sample, the same templates as the CPU
// reference (host+device), float32. One generic kernel per task description (block_sinks.h).
#pragma once

#include "dgcs/backend.h"
#include <vector>

#include "dgcs/problem/block_sinks.h"
#include "dgcs/problem/pick_place_eval.h"

namespace dgcs::cuda {

class CudaBackend final : public Backend {
 public:
  std::string name() const override { return "cuda"; }
  bool supports(const Problem& problem) const override;  // pick-place, handover and assembly problems
  // Host pointers: copies X in, F and J out (a convenience and the parity tests' entry).
  void evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const override;
  // The analytic term (backend.h) on the device: the instances' float parameters and block
  // tables device-resident; one thread per row evaluates the task's template through a sink
  // that folds each block into sq and 2 J^T S^2 phi as it is emitted (J never reaches global
  // memory). x, instance, sq, grad are device pointers; stream a cudaStream_t (nullptr: the
  // default stream); the call is asynchronous on that stream.
  std::unique_ptr<ProblemBatch> prepare(const std::vector<const Problem*>& problems) const override;
  std::unique_ptr<ProblemBatch> prepare(const std::vector<const Problem*>& problems,
                                        const BatchOptions& options) const override;
};

// Device pointers, on `stream` (a cudaStream_t; nullptr: the default stream):
// params: 1 (device copy), X: batch x 28, F: batch x m, J: batch x nnz (nullptr: no Jacobian).
void evaluate_pick_place_device(const pick_place::Params<float>* params, const float* X, int batch, int m, int nnz,
                                float* F, float* J, void* stream);

// The blocks the device emits in one evaluation at x (num_variables values, host memory), in
// order: kind, index, rows, var_mask each, with the problem's float (or double) parameters. The
// parity tests compare them with the host's layout (Problem::blocks): a template must emit the
// same blocks on both sides, or every row after the first difference is misread.
std::vector<blocks::BlockEntry> device_block_layout(const Problem& problem, const float* x);
std::vector<blocks::BlockEntry> device_block_layout(const Problem& problem, const double* x);

// The largest block the analytic-term kernel holds in registers/local memory: rows, and
// rows x cols Jacobian values. prepare() refuses a problem with a larger block, naming it.
constexpr int kMaxBlockRows = 8;
constexpr int kMaxBlockValues = 128;

}  // namespace dgcs::cuda
