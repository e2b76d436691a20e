// The GPU projector's evaluation as an op of its own (batched_projector_gpu.h: evaluate_warp):
// warp::evaluate of projection_warp.cuh, a warp (or a group of 2, 4, 8 warps: the blocks dealt to
// the warps) per point, in any of the warp kernel's evaluation modes, so the parity harness
// (tests/gpu/test_gpu_batched_projector.cpp) compares f and J of each mode with the CPU's
// evaluation directly, not only through whole projections.
#include <cuda_runtime.h>

#include <string>
#include <vector>

#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/cuda/device.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/problem/with_task.h"
#include "projection_warp.cuh"

namespace dgcs::cuda {

namespace {

template <class Eval, class T, int W>
__global__ void __launch_bounds__(warp::kLanes * W)
    evaluate_kernel(const typename Eval::template Params<T>* __restrict__ params, const T* __restrict__ x, int count, int m,
                    int nnz, int blocks, int eval_mode, T* f, T* J, int* table, int* ok) {
  constexpr int n = Eval::Vars::kNumX;
  __shared__ double red[warp::kMaxGroupWarps + 1];
  const int b = blockIdx.x;
  if (b >= count) return;
  const warp::Group<W> grp{int(threadIdx.x), red};
  int* brow = table + size_t(b) * 3 * blocks;
  const bool good = warp::evaluate<Eval, T, W>(*params, x + size_t(b) * n, f + size_t(b) * m, J + size_t(b) * nnz, brow,
                                               brow + blocks, brow + 2 * blocks, m, nnz, blocks, grp, eval_mode);
  if (grp.t == 0) ok[b] = good;
}

template <class Eval, class T>
void launch(int warps, int count, const typename Eval::template Params<T>* p, const T* x, int m, int nnz, int blocks,
            int eval_mode, T* f, T* J, int* table, int* ok) {
  switch (warps) {
    case 1: evaluate_kernel<Eval, T, 1><<<count, warp::kLanes>>>(p, x, count, m, nnz, blocks, eval_mode, f, J, table, ok); break;
    case 2: evaluate_kernel<Eval, T, 2><<<count, 2 * warp::kLanes>>>(p, x, count, m, nnz, blocks, eval_mode, f, J, table, ok); break;
    case 4: evaluate_kernel<Eval, T, 4><<<count, 4 * warp::kLanes>>>(p, x, count, m, nnz, blocks, eval_mode, f, J, table, ok); break;
    case 8: evaluate_kernel<Eval, T, 8><<<count, 8 * warp::kLanes>>>(p, x, count, m, nnz, blocks, eval_mode, f, J, table, ok); break;
    default: throw Error("evaluate_warp: " + std::to_string(warps) + " warps a point (1, 2, 4 or 8)");
  }
}

template <class Eval, class T>
void run(const TaskProblem<Eval>& p, const std::vector<std::vector<double>>& xs, int eval_mode, int warps,
         std::vector<std::vector<double>>& f_out, std::vector<std::vector<double>>& J_out) {
  using Params = typename Eval::template Params<T>;
  constexpr int n = Eval::Vars::kNumX;
  const int m = p.num_constraints(), nnz = p.jacobian_nnz(), blocks = int(p.blocks().size()), count = int(xs.size());
  std::vector<T> hx(size_t(count) * n);
  for (int i = 0; i < count; ++i) {
    DGCS_CHECK(int(xs[size_t(i)].size()) == n, "evaluate_warp: point " + std::to_string(i) + " has " +
                                                   std::to_string(xs[size_t(i)].size()) + " values, the problem " +
                                                   std::to_string(n));
    for (int k = 0; k < n; ++k) hx[size_t(i) * n + k] = T(xs[size_t(i)][size_t(k)]);
  }
  Params hp;
  if constexpr (std::is_same_v<T, float>) hp = p.params_float();
  else hp = p.params();
  DeviceBuffer<Params> d_p(1);
  DeviceBuffer<T> d_x(hx.size()), d_f(size_t(count) * m), d_J(size_t(count) * nnz);
  DeviceBuffer<int> d_table(size_t(count) * 3 * blocks), d_ok(static_cast<size_t>(count));
  d_p.copy_from_host(&hp, 1);
  d_x.copy_from_host(hx.data(), hx.size());
  launch<Eval, T>(warps, count, d_p.data(), d_x.data(), m, nnz, blocks, eval_mode, d_f.data(), d_J.data(), d_table.data(),
                  d_ok.data());
  DGCS_CUDA_CHECK(cudaGetLastError());
  DGCS_CUDA_CHECK(cudaDeviceSynchronize());
  std::vector<T> hf(size_t(count) * m), hJ(size_t(count) * nnz);
  std::vector<int> ok(static_cast<size_t>(count));
  d_f.copy_to_host(hf.data(), hf.size());
  d_J.copy_to_host(hJ.data(), hJ.size());
  d_ok.copy_to_host(ok.data(), ok.size());
  f_out.assign(size_t(count), {});
  J_out.assign(size_t(count), {});
  for (int i = 0; i < count; ++i) {
    DGCS_CHECK(ok[size_t(i)], "evaluate_warp: point " + std::to_string(i) + ": the evaluation's layout differs from the problem's");
    f_out[size_t(i)].assign(hf.begin() + size_t(i) * m, hf.begin() + size_t(i + 1) * m);
    J_out[size_t(i)].assign(hJ.begin() + size_t(i) * nnz, hJ.begin() + size_t(i + 1) * nnz);
  }
}

}  // namespace

void evaluate_warp(const Problem& problem, const std::vector<std::vector<double>>& xs, GpuProjectKernel kernel,
                   const std::string& precision, std::vector<std::vector<double>>* f, std::vector<std::vector<double>>* J,
                   int warps) {
  DGCS_CHECK(f && J, "evaluate_warp: null output");
  DGCS_CHECK(warps == 1 || warps == 2 || warps == 4 || warps == 8,
             "evaluate_warp: " + std::to_string(warps) + " warps a point (1, 2, 4 or 8)");
  DGCS_CHECK(warps == 1 || kernel == GpuProjectKernel::kWarp,
             "evaluate_warp: several warps a point only with kWarp (the blocks dealt to the warps)");
  DGCS_CHECK(precision == "double" || precision == "float",
             "evaluate_warp: precision \"" + precision + "\" (double or float)");
  int mode = -1;
  if (kernel == GpuProjectKernel::kWarp) mode = warp::kEvalCoop;
  else if (kernel == GpuProjectKernel::kWarpLaneEval) mode = warp::kEvalDealt;
  else if (kernel == GpuProjectKernel::kWarpSerialEval) mode = warp::kEvalLane0;
  DGCS_CHECK(mode >= 0, "evaluate_warp: a warp kernel (kWarp, kWarpLaneEval, kWarpSerialEval), not auto or thread");
  f->clear();
  J->clear();
  if (xs.empty()) return;
  const bool known = with_task(problem, [&](const auto& p) {
    using Eval = typename std::decay_t<decltype(p)>::Task;
    if (precision == "float") run<Eval, float>(p, xs, mode, warps, *f, *J);
    else run<Eval, double>(p, xs, mode, warps, *f, *J);
  });
  if (!known) throw Error("evaluate_warp: task \"" + problem.task() + "\" is not supported (pick-place, handover, assembly)");
}

}  // namespace dgcs::cuda
