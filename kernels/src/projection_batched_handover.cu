// The GPU batched projector's kernels and driver for handover (projection_run.cuh).
#include "projection_run.cuh"

namespace dgcs::cuda::projection_detail {

template std::vector<ProjectionResult> run<handover::Eval>(const std::vector<const TaskProblem<handover::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);

}  // namespace dgcs::cuda::projection_detail
