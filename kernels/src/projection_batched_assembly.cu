// The GPU batched projector's kernels and driver for assembly (projection_run.cuh).
#include "projection_run.cuh"

namespace dgcs::cuda::projection_detail {

template std::vector<ProjectionResult> run<assembly::Eval>(const std::vector<const TaskProblem<assembly::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);

}  // namespace dgcs::cuda::projection_detail
