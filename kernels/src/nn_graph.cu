// StepGraph (dgcs/kernels/nn_graph.h): a training step captured on the backend's stream.
#include "dgcs/kernels/nn_graph.h"
#include "nn_internal.cuh"

namespace dgcs::cuda {

StepGraph::StepGraph(dgcs::nn::GanTrainer& trainer) {
  auto* be = dynamic_cast<CudaNnBackend*>(&trainer.backend());
  DGCS_CHECK(be != nullptr, "StepGraph: the trainer does not run on the CUDA backend");
  const cudaStream_t s = trainer.stream().handle ? static_cast<cudaStream_t>(trainer.stream().handle)
                                                 : static_cast<cudaStream_t>(be->stream_handle());
  stream_ = s;
  DGCS_CUDA_CHECK(cudaStreamSynchronize(s));
  DGCS_CUDA_CHECK(cudaStreamBeginCapture(s, cudaStreamCaptureModeThreadLocal));
  cudaGraph_t g = nullptr;
  try {
    trainer.enqueue_step();
  } catch (...) {
    (void)cudaStreamEndCapture(s, &g);  // ends the (invalidated) capture; the partial graph is dropped
    if (g) (void)cudaGraphDestroy(g);
    (void)cudaGetLastError();
    throw;
  }
  DGCS_CUDA_CHECK(cudaStreamEndCapture(s, &g));
  graph_ = g;
  trainer.sync_iteration();  // the capture advanced the host mirror, not the device counter
  DGCS_CUDA_CHECK(cudaGraphGetNodes(g, nullptr, &nodes_));
  cudaGraphExec_t e = nullptr;
  DGCS_CUDA_CHECK(cudaGraphInstantiate(&e, g, 0));
  exec_ = e;
}

StepGraph::~StepGraph() {
  if (exec_) (void)cudaGraphExecDestroy(static_cast<cudaGraphExec_t>(exec_));
  if (graph_) (void)cudaGraphDestroy(static_cast<cudaGraph_t>(graph_));
}

void StepGraph::replay() { DGCS_CUDA_CHECK(cudaGraphLaunch(static_cast<cudaGraphExec_t>(exec_), static_cast<cudaStream_t>(stream_))); }
void StepGraph::synchronize() { DGCS_CUDA_CHECK(cudaStreamSynchronize(static_cast<cudaStream_t>(stream_))); }

}  // namespace dgcs::cuda
