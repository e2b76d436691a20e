// One training step (GanTrainer::enqueue_step) captured in a CUDA graph on the CUDA network
// backend's stream, and replayed: the same kernels in the same order, so a replay gives the same
// bits as an uncaptured step (tests/gpu/test_gpu_nn_parity.cpp). Each replay draws anew: the
// draws read the iteration counter in device memory, which the step itself advances.
// Before capturing, run at least one step uncaptured (it sizes the contexts' and workspace's
// buffers; growing them during capture throws). The analytic term's ProblemBatch must be
// capturable too (device work only on the given stream; no host synchronization).
// The trainer's host mirror of the iteration (GanTrainer::iteration()) is restored after the
// capture (which runs nothing) and does not see replays: GanTrainer::last_log() and
// sync_iteration() read the device counter back; checkpoint() reads it directly.
#pragma once

#include "dgcs/nn/gan_trainer.h"

namespace dgcs::cuda {

class StepGraph {
 public:
  // Captures one step of `trainer` (which must run on a CudaNnBackend); the captured step is
  // not executed by the capture: call replay() to run it.
  explicit StepGraph(dgcs::nn::GanTrainer& trainer);
  ~StepGraph();
  StepGraph(const StepGraph&) = delete;
  StepGraph& operator=(const StepGraph&) = delete;
  void replay();       // queues one step on the trainer's stream
  void synchronize();  // waits for the replays queued so far
  std::size_t nodes() const { return nodes_; }

 private:
  void* stream_ = nullptr;  // cudaStream_t
  void* graph_ = nullptr;   // cudaGraph_t
  void* exec_ = nullptr;    // cudaGraphExec_t
  std::size_t nodes_ = 0;
};

}  // namespace dgcs::cuda
