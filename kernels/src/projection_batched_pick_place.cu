// The GPU batched projector's kernels and driver for pick-place (projection_run.cuh).
#include "projection_run.cuh"

namespace dgcs::cuda::projection_detail {

template std::vector<ProjectionResult> run<pick_place::Eval>(const std::vector<const TaskProblem<pick_place::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);

}  // namespace dgcs::cuda::projection_detail
