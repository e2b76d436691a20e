// The batched projector on the GPU (issue 15): the method of batched::project_one
// (core/projection/include/dgcs/projection/batched_projector.h, the host+device template the CPU
// driver batched.h runs over threads) in a CUDA kernel, one problem per warp or per thread
// (GpuProjectKernel), for pick-place, handover and assembly. Every result is certified on the
// host by the CPU's check (certify_batched_result: check_violation in double, feasible iff max
// violation <= options.feasibility_tolerance).
//
// Precision follows BatchedOptions::precision exactly as on the CPU: "double" runs the whole
// iteration in double on the device; "float" runs it in float32 until float_tol (or a stop),
// then the double polish from the float iterate (no seed pull), unless the float pass stalled
// or met a NaN / Inf (then x is the float iterate). Same settings (batched_settings), same
// stopping rules, same status codes.
//
// Device memory: per problem, work_reals(n, m, nnz, stall_iterations) doubles (the float pass
// uses the same memory as floats), work_ints ints, m flags and 4 n values for seed and x, in
// global memory; batches larger than kGpuProjectChunk are run in chunks of that size. No host
// round trip per iteration: one kernel launch per chunk, each warp (or thread) exits when its
// problem stops. This header needs no CUDA headers (cudaStream_t is declared as the runtime does).
#pragma once

#include <string>
#include <vector>

#include "dgcs/problem/problem.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/projector.h"

struct CUstream_st;
typedef struct CUstream_st* cudaStream_t;  // as <cuda_runtime_api.h> declares it

namespace dgcs::cuda {

constexpr int kGpuProjectChunk = 16384;  // problems per kernel launch (bounds the work memory)

// Which kernel projects. kWarp: one warp per problem (the linear algebra over 32 lanes, the
// system's matrix in shared memory; the task's evaluation on every lane, its collision searches
// spread over the lanes: block_lanes.h): the lowest latency.
// A warp kernel's problem may also take a group of 2, 4 or 8 warps (BatchedOptions::
// gpu_warps_per_problem; auto: the most that keeps the batch on the device at once), the same
// steps as one warp up to rounding: 16 seeds to the first converged 1.4-1.9x sooner at 8 warps (H200).
// kThread: one thread per problem (batched::project_seed, the CPU's code): slower per problem,
// but a batch larger than the device holds as warps is all in flight at once; only where it is
// asked for. kAuto: kWarp at any batch, with the most warps a problem (8, 4, 2, 1) at which the
// device holds the chunk at once. Measured past the capacity (16384 Rand seeds of one easy
// instance, seeds to certified solutions, one warp / thread; docs/projection-speed.md): H200
// 343 / 486 ms (pick-place), 1995 / 3515 (assembly), 3559 / 4257 (handover).
// kWarpLaneEval: the warp kernel with the task's blocks dealt to the 32 lanes (LaneSink,
// 2026-12-24): the same bits as kWarpSerialEval (GpuBatchedProjector's lane test), but no
// faster (H200, 1000 seeds: -0.8 to +0.6 % on every task; docs/projection-speed.md), so opt-in;
// auto never picks it. kWarpSerialEval: the warp kernel with the evaluation on lane 0 alone
// (kWarp before 2026-12-25; the baseline of the lanes' searches; kWarp equals it up to rounding).
// kWarpScatterAssembly: kWarp with the assembly of J^T J in its scatter form at every group size
// (one block after another, a barrier between; the same bits: the baseline of the gathered
// assembly, which kWarp takes from 4 warps a problem).
enum class GpuProjectKernel { kAuto, kWarp, kThread, kWarpLaneEval, kWarpSerialEval, kWarpScatterAssembly };

// Where a call's time went (wall clock on the host): device the uploads, the kernel launches
// and the copies back, synchronized; certify the host's check of every result; the kernel
// that ran ("warp", "thread", "warp-lane-eval", "warp-serial-eval" or "warp-scatter-assembly").
struct GpuProjectTimes {
  double device_ms = 0, certify_ms = 0;
  const char* kernel = "";
  int warps_per_problem = 0;  // the warp kernels' group size that ran (BatchedOptions::gpu_warps_per_problem); 0: thread kernel
  // In: measure the warp kernel's phases (clock64 around each; a profiling aid, not for speed
  // runs). Out, when it was on and a warp kernel ran: mean SM cycles per problem spent in the
  // evaluation (f and J), the assembly of the system (J^T J, g, the diagonal), the Cholesky
  // factorization, the two triangular solves, the activity and bound updates, and in all
  // (project_seed as a whole: the rest is merit, the trial point and bookkeeping); the slowest
  // problem's total too. Summed over the float pass and the polish.
  bool phases = false;
  double eval_cycles = 0, assemble_cycles = 0, factor_cycles = 0, solve_cycles = 0, active_cycles = 0,
         total_cycles = 0, max_total_cycles = 0;
  // With kWarp (the cooperative evaluation): the evaluation's cycles by block, mean per problem:
  // [0] from its start to the first block, [1 + b] block b up to the next block's start (shared
  // work between blocks, such as the kinematics, counts to the block before it).
  std::vector<double> block_cycles;
};

// Whether project_batched below can run here: a CUDA device is present (never throws).
bool gpu_projector_available();

// The GPU twin of dgcs::project_batched (batched.h): results in the order of seeds, each
// certified on the host. The kernels and copies are enqueued on
// `stream` (nullptr: the default stream), which is synchronized before the results are
// certified (on options.threads host threads; < 0: one per online CPU); wall_ms of each result
// is the whole call's wall time divided by the number of seeds (one launch serves them all);
// *times (if given) splits the call's time. Throws dgcs::Error for an unsupported problem (naming its
// task), bad options, a seed of the wrong size (naming its index), or a CUDA failure.
std::vector<ProjectionResult> project_batched(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options = {}, cudaStream_t stream = nullptr,
                                              GpuProjectTimes* times = nullptr, GpuProjectKernel kernel = GpuProjectKernel::kAuto);

// One problem per seed, of different instances of one task: seed i projected onto
// *problems[instance[i]]. The problems must all be of one task (pick-place, handover or
// assembly); their row counts may differ. Throws as above, and for an instance index out of
// range or problems of different tasks.
std::vector<ProjectionResult> project_batched(const std::vector<const Problem*>& problems, const std::vector<int>& instance,
                                              const std::vector<std::vector<double>>& seeds,
                                              const BatchedOptions& options = {}, cudaStream_t stream = nullptr,
                                              GpuProjectTimes* times = nullptr, GpuProjectKernel kernel = GpuProjectKernel::kAuto);

// The GPU's hybrid: project_batched above on every seed, then the Ipopt pool on every
// uncertified one (project_hybrid_from: from the GPU's x when its violation is <=
// warm_start_violation, else from the seed). paths: ProjectionPath::kBatched is "certified by
// the GPU" here.
std::vector<ProjectionResult> project_hybrid(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                             const HybridOptions& options, std::vector<ProjectionPath>* paths = nullptr,
                                             cudaStream_t stream = nullptr);

// The warp kernel's evaluation alone, for the parity harness: f (num_constraints) and J
// (jacobian_nnz, Problem's layout) of `problem` at each x, a warp per point, in the evaluation
// mode of `kernel` (kWarp: every lane, the searches over the lanes; kWarpLaneEval: blocks dealt
// to lanes; kWarpSerialEval: lane 0), in "double" or "float" (x rounded to float, the float
// parameters). warps: a group of 1, 2, 4 or 8 warps per point (more than one: kWarp only; the
// blocks dealt to the warps, as BatchedOptions::gpu_warps_per_problem does). Throws dgcs::Error
// for another kernel, a point of the wrong size, bad warps, an unsupported task or a CUDA failure.
void evaluate_warp(const Problem& problem, const std::vector<std::vector<double>>& xs, GpuProjectKernel kernel,
                   const std::string& precision, std::vector<std::vector<double>>* f, std::vector<std::vector<double>>* J,
                   int warps = 1);

// Several GPUs of this process (issue 16): the seeds cut into `gpus` contiguous slices, slice r
// projected by project_batched above on CUDA device r (a host thread each; the certification's
// threads shared out), the results in the order of the seeds. gpus 1 is project_batched on the
// current device. Every result is certified as in one call; kAuto picks the kernel per slice, so a
// slice may run the other kernel than one call would and its bits may differ. Throws dgcs::Error for gpus
// < 1 or more than the devices present, and as project_batched (the first slice's error).
// BatchedOptions::stop_after_converged counts per slice, in both overloads and the hybrid below:
// each GPU stops its own slice once K of its problems converged (so up to gpus x K converge, and
// which ones depends on gpus).
std::vector<ProjectionResult> project_batched_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus);
// Seeds of several instances (as the multi-instance project_batched above) on `gpus` GPUs,
// contiguous slices, every slice with `kernel` (not kAuto: a seed's result must not depend on the
// slice, so the bits do not depend on gpus). The dataset's "gpu" projector (kThread).
std::vector<ProjectionResult> project_batched_on_gpus(const std::vector<const Problem*>& problems,
                                                      const std::vector<int>& instance,
                                                      const std::vector<std::vector<double>>& seeds,
                                                      const BatchedOptions& options, int gpus, GpuProjectKernel kernel);
// The hybrid with the GPU part on `gpus` GPUs (project_batched_on_gpus), then the Ipopt pool.
std::vector<ProjectionResult> project_hybrid_on_gpus(const Problem& problem, const std::vector<std::vector<double>>& seeds,
                                                     const HybridOptions& options, int gpus,
                                                     std::vector<ProjectionPath>* paths = nullptr);

}  // namespace dgcs::cuda
