// The GPU batched projector's kernels and its driver template run<Eval> (projection_batched.cu
// has the public API; see its header comment for the method and the memory). One translation
// unit per task instantiates run<Eval> (projection_batched_<task>.cu), so the three tasks'
// kernels compile in parallel; the others see only the extern declarations at the end.
#pragma once

#include <cuda_runtime.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "dgcs/cuda/batched_projector_gpu.h"
#include "dgcs/cuda/device.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/problem/with_task.h"
#include "dgcs/projection/batched.h"
#include "dgcs/projection/batched_projector.h"
#include "dgcs/projection/pool.h"
#include "projection_warp.cuh"

namespace dgcs::cuda::projection_detail {

using Clock = std::chrono::steady_clock;

constexpr int kThreadBlockMax = 64;  // the thread kernel's largest block (its per-thread state is large)

// What the kernel needs of one instance besides its parameters.
struct InstanceInfo {
  int m, nnz, blocks;
  int row_begin;  // into the concatenated row_ineq table
};

struct KernelArgs {
  const InstanceInfo* info;
  int instances;
  const unsigned char* row_ineq;          // sum of m over instances
  const float* lower_f;                   // instances x n
  const float* upper_f;
  const double* lower_d;
  const double* upper_d;
  const double* seeds;                    // batch x n
  const int* instance;                    // batch
  int batch;
  int use_float;                          // 1: float, then the double polish
  int eval_mode;                          // warp kernel: a warp::EvalMode
  batched::Settings<float> sf;
  batched::Settings<double> sd, sp;       // the double iteration, the polish
  double* reals;                          // batch x reals_stride
  long reals_stride;
  int* ints;                              // batch x ints_stride
  long ints_stride;
  unsigned char* flags;                   // batch x flags_stride
  long flags_stride;
  double* dbuf;                           // batch x 2n: the polish's seed, x (the result)
  float* fbuf;                            // batch x 2n: the float seed, the float x
  int* status;                            // batch
  int* iterations;                        // batch
  long long* phase_cycles;                // batch x warp::kProfileSlots, zeroed; null: no phase clock
  int* converged;                         // the call's converged count (warp kernel's stop rule), zeroed
  int stop_after;                         // BatchedOptions::stop_after_converged (0: off)
  int gather;                             // warp kernel: 1 the gathered assembly, 0 the scatter form
  int pair_items_cap;                     // warp kernel: the pair-list entries each problem's ints hold
};

// Registers: W = 1, 4, 8 as many as the compiler wants (255: the register file holds 8 warps an
// SM); W = 2 is held to 128 a thread (8 blocks of 2 warps an SM), so that a batch of one wave
// (1000 seeds on an H100) fits with two warps a problem too. The spills cost less than the second
// warp gains: 1000 seeds 3-14 % faster than one warp (H200, warps_per_problem's numbers).
template <int W>
constexpr int kMinBlocksPerSm = W == 2 ? 8 : 1;

template <class Eval, int W>
__global__ void __launch_bounds__(warp::kLanes * W, kMinBlocksPerSm<W>)
    project_kernel(const typename Eval::template Params<float>* __restrict__ pf,
                   const typename Eval::template Params<double>* __restrict__ pd, KernelArgs a) {
  constexpr int n = Eval::Vars::kNumX;
  extern __shared__ double shared_work[];  // warp::shared_bytes(n)
  __shared__ double red[warp::kMaxGroupWarps + 1];  // the group's reductions (W > 1)
  const int b = blockIdx.x;  // one group of W warps (the block) per problem
  const warp::Group<W> grp{int(threadIdx.x), red};
  const int lane = grp.t;
  if (b >= a.batch) return;
  const double* seed = a.seeds + size_t(b) * n;
  double* dseed = a.dbuf + size_t(b) * 2 * n;
  double* dx = dseed + n;
  const int i = a.instance[b];
  if (i < 0 || i >= a.instances) {  // the host checks; never a silent answer
    for (int k = lane; k < n; k += warp::Group<W>::kThreads) dx[k] = seed[k];
    if (lane == 0) {
      a.status[b] = batched::kLayoutMismatch;
      a.iterations[b] = 0;
    }
    return;
  }
  const InstanceInfo inf = a.info[i];
  warp::Work<double> wd{a.reals + size_t(b) * a.reals_stride, a.ints + size_t(b) * a.ints_stride,
                        a.flags + size_t(b) * a.flags_stride, shared_work, a.pair_items_cap};
  warp::Work<float> wf{reinterpret_cast<float*>(wd.reals), wd.ints, wd.flags,
                       reinterpret_cast<float*>(shared_work), a.pair_items_cap};  // the float pass ends first
  const batched::Layout<double> Ld{n, inf.m, inf.nnz, inf.blocks, a.row_ineq + inf.row_begin,
                                   a.lower_d + size_t(i) * n, a.upper_d + size_t(i) * n};
  const batched::Layout<float> Lf{n, inf.m, inf.nnz, inf.blocks, a.row_ineq + inf.row_begin,
                                  a.lower_f + size_t(i) * n, a.upper_f + size_t(i) * n};
  float* fseed = a.fbuf + size_t(b) * 2 * n;
  int it = 0;
  long long* prof = a.phase_cycles ? a.phase_cycles + size_t(b) * warp::kProfileSlots : nullptr;
  warp::PhaseClock clk{prof, lane};
  clk.start();
  const int st = warp::project_seed<Eval, W>(pf[i], pd[i], Lf, Ld, seed, a.use_float != 0, a.sf, a.sd, a.sp, wf, wd,
                                             fseed, fseed + n, dseed, dx, &it, grp, a.eval_mode, prof,
                                             a.stop_after > 0 ? a.converged : nullptr, a.stop_after, a.gather != 0);
  clk.stop(warp::kPhaseTotal);
  if (lane == 0 && a.stop_after > 0 && st == batched::kConverged) atomicAdd(a.converged, 1);
  if (lane == 0) {
    a.status[b] = st;
    a.iterations[b] = it;
  }
}

// One thread per problem: batched::project_seed itself (the CPU's code path), the problems spread
// over every SM (threads_per_thread_block). Slower per problem than a warp (one lane runs the
// linear algebra's dependent chains), but it keeps a whole large batch in flight at once.
template <class Eval>
__global__ void __launch_bounds__(kThreadBlockMax)
    project_kernel_thread(const typename Eval::template Params<float>* __restrict__ pf,
                          const typename Eval::template Params<double>* __restrict__ pd, KernelArgs a) {
  constexpr int n = Eval::Vars::kNumX;
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= a.batch) return;
  const double* seed = a.seeds + size_t(b) * n;
  double* dseed = a.dbuf + size_t(b) * 2 * n;
  double* dx = dseed + n;
  const int i = a.instance[b];
  if (i < 0 || i >= a.instances) {  // the host checks; never a silent answer
    for (int k = 0; k < n; ++k) dx[k] = seed[k];
    a.status[b] = batched::kLayoutMismatch;
    a.iterations[b] = 0;
    return;
  }
  const InstanceInfo inf = a.info[i];
  batched::Work<double> wd{a.reals + size_t(b) * a.reals_stride, a.ints + size_t(b) * a.ints_stride,
                           a.flags + size_t(b) * a.flags_stride};
  batched::Work<float> wf{reinterpret_cast<float*>(wd.reals), wd.ints, wd.flags};  // the float pass ends first
  const batched::Layout<double> Ld{n, inf.m, inf.nnz, inf.blocks, a.row_ineq + inf.row_begin,
                                   a.lower_d + size_t(i) * n, a.upper_d + size_t(i) * n};
  const batched::Layout<float> Lf{n, inf.m, inf.nnz, inf.blocks, a.row_ineq + inf.row_begin,
                                  a.lower_f + size_t(i) * n, a.upper_f + size_t(i) * n};
  float* fseed = a.fbuf + size_t(b) * 2 * n;
  int it = 0;
  const int st = batched::project_seed<Eval>(pf[i], pd[i], Lf, Ld, seed, a.use_float != 0, a.sf, a.sd, a.sp, wf, wd,
                                             fseed, fseed + n, dseed, dx, &it);
  a.status[b] = st;
  a.iterations[b] = it;
}

// Per device (the calling thread's current one): several GPUs of one process each run their own
// calls at once (project_batched_on_gpus), so the SM count and the work arena are kept per device.
constexpr int kMaxDevices = 64;

// Defined once, in projection_batched.cu (the SM count and the arena are per device, per process).
int current_device();
int sm_count();                              // the current device's SMs (1 if it cannot be asked)
int threads_per_thread_block(int batch);     // the thread kernel's block size for a batch

// The gathered assembly of J^T J (warp::assemble_gather) from this many warps a problem, the
// scatter form (warp::assemble) below: the same bits either way (GpuBatchedProjector's gathered
// test), so only the speed decides. Measured (H100, one call, 2026-12-25,
// bench/results/gpu_projector_gather_2026-12-25): 16 seeds at 8 warps, to the first converged,
// gathered / scatter 2.92 / 3.40 ms (pick-place), 13.22 / 14.61 (handover), 12.63 / 13.56
// (assembly); 1000 seeds at 2 warps 59.8 / 61.8, 380.5 / 338.0, 277.1 / 245.0 ms, at 1 warp
// 70.8 / 68.0, 455.2 / 347.2, 360.0 / 280.3 ms. 4 warps: not measured (taken as 8).
constexpr int kGatherFromWarps = 4;

// How many warp-kernel problems of W warps each the device holds at once (its occupancy for that
// kernel). Asked once per device and kernel: auto asks up to three of them (8, 4, 2 warps) on every call.
template <class Eval, int W>
int warp_capacity() {
  static std::array<std::atomic<int>, kMaxDevices> cache{};  // 0: not asked yet
  const int dev = current_device();
  int capacity = cache[size_t(dev)].load();
  if (capacity > 0) return capacity;
  int per_sm = 0;
  DGCS_CUDA_CHECK(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&per_sm, project_kernel<Eval, W>, warp::kLanes * W,
                                                               warp::shared_bytes(Eval::Vars::kNumX)));
  capacity = std::max(1, per_sm) * sm_count();
  cache[size_t(dev)].store(capacity);
  return capacity;
}

// The warps per problem of the warp kernel: `asked` (BatchedOptions::gpu_warps_per_problem) when
// set; auto (0): the most of 8, 4, 2 with which the device holds the whole chunk at once, else 1.
// So a small batch (the first feasible sample's 16 seeds) takes the idle SMs' warps, and 1000
// seeds on a 132-SM card run with two warps a problem (the 128-register kernel: 8 problems an
// SM). Measured (H200, 2026-12-25, docs/projection-speed.md): 16 seeds to the first converged,
// median over 30 instances, W 1 / 4 / 8: 5.7 / 4.0 / 3.9 ms (pick-place), 25.1 / 14.5 / 13.0
// (handover); 1000 seeds, W 1 / 2: 66.4 / 61.9, 340.4 / 331.9, 279.0 / 241.3 ms. W changes the
// results only by rounding (projection_warp.cuh: Group), so a seed's bits may depend on the batch
// size under auto (set W to fix them). Only the cooperative evaluation (kWarp) has groups.
template <class Eval>
int warps_per_problem(int asked, int chunk, int eval_mode) {
  if (eval_mode != warp::kEvalCoop) return 1;
  if (asked > 0) return asked;
  if (chunk <= warp_capacity<Eval, 8>()) return 8;
  if (chunk <= warp_capacity<Eval, 4>()) return 4;
  if (chunk <= warp_capacity<Eval, 2>()) return 2;
  return 1;
}

template <class Eval>
void launch_warp_kernel(int W, int problems, std::size_t shared, cudaStream_t stream,
                        const typename Eval::template Params<float>* pf, const typename Eval::template Params<double>* pd,
                        const KernelArgs& a) {
  switch (W) {
    case 1: project_kernel<Eval, 1><<<problems, warp::kLanes, shared, stream>>>(pf, pd, a); break;
    case 2: project_kernel<Eval, 2><<<problems, 2 * warp::kLanes, shared, stream>>>(pf, pd, a); break;
    case 4: project_kernel<Eval, 4><<<problems, 4 * warp::kLanes, shared, stream>>>(pf, pd, a); break;
    case 8: project_kernel<Eval, 8><<<problems, 8 * warp::kLanes, shared, stream>>>(pf, pd, a); break;
    default: throw Error("gpu batched projector: " + std::to_string(W) + " warps per problem (1, 2, 4 or 8)");
  }
}

// Device memory kept between calls: one grow-only arena per device, carved per call. One call at a
// time uses a device's arena (the mutex), whatever the thread. Freed at exit without a word (the runtime may be
// unloading by then: cudaFree's error is of no use).
struct Arena {
  std::mutex mutex;
  unsigned char* base = nullptr;
  std::size_t size = 0, used = 0;
  Arena() = default;
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  ~Arena() {
    if (base) (void)cudaFree(base);
  }
  void reserve(std::size_t total) {
    used = 0;
    if (size >= total) return;
    if (base) DGCS_CUDA_CHECK(cudaFree(base));
    base = nullptr;
    size = 0;
    const std::size_t want = total + total / 4;
    void* p = nullptr;
    DGCS_CUDA_CHECK(cudaMalloc(&p, want));
    base = static_cast<unsigned char*>(p);
    size = want;
  }
  template <class T>
  T* take(std::size_t count) {
    used = (used + 255) / 256 * 256;
    T* p = reinterpret_cast<T*>(base + used);
    used += count * sizeof(T);
    return p;
  }
};

Arena& arena();  // the current device's
inline std::size_t aligned(std::size_t bytes) { return (bytes + 255) / 256 * 256; }

template <class Eval>
std::vector<ProjectionResult> run(const std::vector<const TaskProblem<Eval>*>& P, const std::vector<int>& instance,
                                  const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                  cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel) {
  using ParamsF = typename Eval::template Params<float>;
  using ParamsD = typename Eval::template Params<double>;
  constexpr int n = Eval::Vars::kNumX;
  const auto t_start = Clock::now();
  const int instances = int(P.size());
  std::vector<ParamsF> pf;
  std::vector<ParamsD> pd;
  std::vector<InstanceInfo> info;
  std::vector<unsigned char> row_ineq;
  std::vector<float> lf, uf;
  std::vector<double> ld, ud;
  int m_max = 0, nnz_max = 0, b_max = 0, items_max = 0;
  for (int k = 0; k < instances; ++k) {
    const TaskProblem<Eval>& p = *P[size_t(k)];
    DGCS_CHECK(p.num_variables() == n, "gpu batched projector: problem " + std::to_string(k) + " has " +
                                           std::to_string(p.num_variables()) + " variables, its task " + std::to_string(n));
    pf.push_back(p.params_float());
    pd.push_back(p.params());
    const int m = p.num_constraints(), nnz = p.jacobian_nnz(), nb = int(p.blocks().size());
    info.push_back({m, nnz, nb, int(row_ineq.size())});
    const std::size_t r0 = row_ineq.size();
    row_ineq.resize(r0 + size_t(m), 0);
    for (const auto& bl : p.blocks())
      for (int r = 0; r < bl.rows; ++r) row_ineq[r0 + size_t(bl.row + r)] = bl.type == ConstraintType::kInequality;
    for (int j = 0; j < n; ++j) {
      ld.push_back(p.lower()[size_t(j)]);
      ud.push_back(p.upper()[size_t(j)]);
      lf.push_back(float(p.lower()[size_t(j)]));
      uf.push_back(float(p.upper()[size_t(j)]));
    }
    int items = 0;  // the warp kernel's assembly lists (warp::block_tables)
    for (const auto& bl : p.blocks()) {
      int mask = 0;
      for (const int v : bl.vars) mask |= 1 << v;
      items += warp::pair_items_of_mask<typename Eval::Vars>(mask);
    }
    items_max = std::max(items_max, items);
    m_max = std::max(m_max, m);
    nnz_max = std::max(nnz_max, nnz);
    b_max = std::max(b_max, nb);
  }
  const int batch_all = int(seeds.size());
  std::vector<int> status(static_cast<size_t>(batch_all)), iters(static_cast<size_t>(batch_all));
  std::vector<double> xout(size_t(batch_all) * n);
  const int K = o.stall_iterations;
  const int chunk = std::min(batch_all, kGpuProjectChunk);
  // auto: the warp kernel at any batch size; its warps per problem: warps_per_problem below. Past
  // the device's capacity, one warp a problem (the scatter form, kGatherFromWarps) has the higher
  // throughput on every task. 16384 Rand seeds of one easy instance, seeds to certified solutions,
  // warp / thread ms, H200 (2026-12-25, session 15): 343 / 486 (pick-place), 1995 / 3515
  // (assembly), 3559 / 4257 (handover; 4096 seeds: 1010 / 2796). The H100's 4486 / 4406 on
  // handover (session 14) had the gathered form at one warp, no longer used there. The thread
  // kernel runs only where it is asked for.
  const bool use_warp = kernel != GpuProjectKernel::kThread;
  const long R = use_warp ? warp::work_reals(n, m_max, nnz_max, K) : batched::work_reals(n, m_max, nnz_max, K);
  const long I = use_warp ? warp::work_ints(n, nnz_max, b_max, Eval::Vars::kCount, items_max) : batched::work_ints(n, b_max),
             F = std::max(m_max, 1);
  const int eval_mode = kernel == GpuProjectKernel::kWarpLaneEval     ? warp::kEvalDealt
                        : kernel == GpuProjectKernel::kWarpSerialEval ? warp::kEvalLane0
                                                                      : warp::kEvalCoop;
  const int W = use_warp ? warps_per_problem<Eval>(o.gpu_warps_per_problem, chunk, eval_mode) : 1;
  if (times) times->warps_per_problem = use_warp ? W : 0;
  if (times)
    times->kernel = !use_warp                                        ? "thread"
                    : eval_mode == warp::kEvalDealt                  ? "warp-lane-eval"
                    : eval_mode == warp::kEvalLane0                  ? "warp-serial-eval"
                    : kernel == GpuProjectKernel::kWarpScatterAssembly ? "warp-scatter-assembly"
                                                                     : "warp";
  const bool phases = times && times->phases && use_warp;
  std::vector<long long> phase_host(phases ? size_t(chunk) * warp::kProfileSlots : 0);
  std::array<double, warp::kProfileSlots> phase_sum{};
  double phase_max_total = 0;

  KernelArgs a{};
  a.instances = instances;
  a.use_float = o.precision == "float";
  a.eval_mode = eval_mode;
  a.gather = kernel != GpuProjectKernel::kWarpScatterAssembly && W >= kGatherFromWarps;
  a.pair_items_cap = items_max;
  a.sf = batched_settings<float>(o, false);
  a.sd = batched_settings<double>(o, false);
  a.sp = batched_settings<double>(o, true);
  a.reals_stride = R;
  a.ints_stride = I;
  a.flags_stride = F;
  {
    Arena& ar = arena();
    std::lock_guard<std::mutex> lock(ar.mutex);
    const std::size_t need =
        aligned(sizeof(ParamsF) * instances) + aligned(sizeof(ParamsD) * instances) +
        aligned(sizeof(InstanceInfo) * instances) + aligned(row_ineq.size() + 1) + 2 * aligned(sizeof(float) * lf.size()) +
        2 * aligned(sizeof(double) * ld.size()) + aligned(sizeof(double) * size_t(chunk) * n) +
        aligned(sizeof(int) * size_t(chunk)) * 3 + aligned(sizeof(double) * size_t(chunk) * size_t(R)) +
        aligned(sizeof(int) * size_t(chunk) * size_t(I)) + aligned(size_t(chunk) * size_t(F)) +
        aligned(sizeof(double) * size_t(chunk) * 2 * n) + aligned(sizeof(float) * size_t(chunk) * 2 * n) +
        (phases ? aligned(sizeof(long long) * size_t(chunk) * warp::kProfileSlots) : 0) + aligned(sizeof(int)) + 4096;
    ar.reserve(need);
    auto up = [&](void* dst, const void* src, std::size_t bytes) {
      if (bytes) DGCS_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyHostToDevice, stream));
    };
    ParamsF* d_pf = ar.take<ParamsF>(size_t(instances));
    ParamsD* d_pd = ar.take<ParamsD>(size_t(instances));
    InstanceInfo* d_info = ar.take<InstanceInfo>(size_t(instances));
    unsigned char* d_rows = ar.take<unsigned char>(row_ineq.size() + 1);
    float* d_lf = ar.take<float>(lf.size());
    float* d_uf = ar.take<float>(uf.size());
    double* d_ld = ar.take<double>(ld.size());
    double* d_ud = ar.take<double>(ud.size());
    double* d_seeds = ar.take<double>(size_t(chunk) * n);
    int* d_inst = ar.take<int>(size_t(chunk));
    int* d_status = ar.take<int>(size_t(chunk));
    int* d_iters = ar.take<int>(size_t(chunk));
    a.reals = ar.take<double>(size_t(chunk) * size_t(R));
    a.ints = ar.take<int>(size_t(chunk) * size_t(I));
    a.flags = ar.take<unsigned char>(size_t(chunk) * size_t(F));
    a.dbuf = ar.take<double>(size_t(chunk) * 2 * n);
    a.fbuf = ar.take<float>(size_t(chunk) * 2 * n);
    a.phase_cycles = phases ? ar.take<long long>(size_t(chunk) * warp::kProfileSlots) : nullptr;
    a.converged = ar.take<int>(1);
    a.stop_after = use_warp ? o.stop_after_converged : 0;
    DGCS_CUDA_CHECK(cudaMemsetAsync(a.converged, 0, sizeof(int), stream));  // once a call: the rule spans its chunks
    DGCS_CHECK(ar.used <= ar.size, "gpu batched projector: work arena too small (a bug)");
    up(d_pf, pf.data(), sizeof(ParamsF) * pf.size());
    up(d_pd, pd.data(), sizeof(ParamsD) * pd.size());
    up(d_info, info.data(), sizeof(InstanceInfo) * info.size());
    up(d_rows, row_ineq.data(), row_ineq.size());
    up(d_lf, lf.data(), sizeof(float) * lf.size());
    up(d_uf, uf.data(), sizeof(float) * uf.size());
    up(d_ld, ld.data(), sizeof(double) * ld.size());
    up(d_ud, ud.data(), sizeof(double) * ud.size());
    a.info = d_info;
    a.row_ineq = d_rows;
    a.lower_f = d_lf;
    a.upper_f = d_uf;
    a.lower_d = d_ld;
    a.upper_d = d_ud;
    a.seeds = d_seeds;
    a.instance = d_inst;
    a.status = d_status;
    a.iterations = d_iters;
    std::vector<double> hseeds(size_t(chunk) * n), hd(size_t(chunk) * 2 * n);
    for (int c0 = 0; c0 < batch_all; c0 += chunk) {
      const int c = std::min(chunk, batch_all - c0);
      for (int b = 0; b < c; ++b) std::memcpy(&hseeds[size_t(b) * n], seeds[size_t(c0 + b)].data(), sizeof(double) * n);
      up(d_seeds, hseeds.data(), sizeof(double) * size_t(c) * n);
      up(d_inst, instance.data() + c0, sizeof(int) * size_t(c));
      a.batch = c;
      if (phases)
        DGCS_CUDA_CHECK(cudaMemsetAsync(a.phase_cycles, 0, sizeof(long long) * size_t(c) * warp::kProfileSlots, stream));
      if (use_warp) {
        launch_warp_kernel<Eval>(W, c, warp::shared_bytes(n), stream, d_pf, d_pd, a);
      } else {
        const int tpb = threads_per_thread_block(c);
        project_kernel_thread<Eval><<<(c + tpb - 1) / tpb, tpb, 0, stream>>>(d_pf, d_pd, a);
      }
      DGCS_CUDA_CHECK(cudaGetLastError());
      DGCS_CUDA_CHECK(cudaMemcpyAsync(status.data() + c0, d_status, sizeof(int) * size_t(c), cudaMemcpyDeviceToHost, stream));
      DGCS_CUDA_CHECK(cudaMemcpyAsync(iters.data() + c0, d_iters, sizeof(int) * size_t(c), cudaMemcpyDeviceToHost, stream));
      DGCS_CUDA_CHECK(cudaMemcpyAsync(hd.data(), a.dbuf, sizeof(double) * size_t(c) * 2 * n, cudaMemcpyDeviceToHost, stream));
      if (phases)
        DGCS_CUDA_CHECK(cudaMemcpyAsync(phase_host.data(), a.phase_cycles, sizeof(long long) * size_t(c) * warp::kProfileSlots,
                                        cudaMemcpyDeviceToHost, stream));
      DGCS_CUDA_CHECK(cudaStreamSynchronize(stream));
      for (int b = 0; b < c && phases; ++b) {
        const long long* ph = &phase_host[size_t(b) * warp::kProfileSlots];
        for (int k = 0; k < warp::kProfileSlots; ++k) phase_sum[size_t(k)] += double(ph[k]);
        phase_max_total = std::max(phase_max_total, double(ph[warp::kPhaseTotal]));
      }
      for (int b = 0; b < c; ++b)
        std::memcpy(&xout[size_t(c0 + b) * n], &hd[size_t(b) * 2 * n + n], sizeof(double) * n);
    }
  }
  // Certification on the host, the CPU's check, over host threads.
  const auto t_certify = Clock::now();
  std::vector<ProjectionResult> out(static_cast<size_t>(batch_all));
  const int threads = std::max(1, std::min<int>(o.threads < 0 ? online_cpus() : std::max(1, o.threads),
                                                std::max(1, batch_all / 64)));
  auto certify = [&](int t) {
    for (int b = t; b < batch_all; b += threads) {
      const int k = instance[size_t(b)];
      out[size_t(b)] = certify_batched_result(*P[size_t(k)], seeds[size_t(b)],
                                              std::vector<double>(xout.begin() + size_t(b) * n, xout.begin() + size_t(b + 1) * n),
                                              status[size_t(b)], iters[size_t(b)], o.feasibility_tolerance);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(certify, t);
  certify(0);
  for (auto& th : pool) th.join();
  const auto t_end = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(t_end - t_start).count();
  if (times) {
    times->device_ms = std::chrono::duration<double, std::milli>(t_certify - t_start).count();
    times->certify_ms = std::chrono::duration<double, std::milli>(t_end - t_certify).count();
    if (phases && batch_all > 0) {
      const double per = 1.0 / batch_all;
      times->eval_cycles = phase_sum[warp::kPhaseEval] * per;
      times->assemble_cycles = phase_sum[warp::kPhaseAssemble] * per;
      times->factor_cycles = phase_sum[warp::kPhaseFactor] * per;
      times->solve_cycles = phase_sum[warp::kPhaseSolve] * per;
      times->active_cycles = phase_sum[warp::kPhaseActive] * per;
      times->total_cycles = phase_sum[warp::kPhaseTotal] * per;
      times->max_total_cycles = phase_max_total;
      if (eval_mode == warp::kEvalCoop) {
        times->block_cycles.assign(size_t(b_max) + 1, 0.0);
        for (int k = 0; k <= b_max && k < warp::kBlockSlots; ++k)
          times->block_cycles[size_t(k)] = phase_sum[size_t(warp::kPhases + k)] * per;
      }
    }
  }
  for (auto& r : out) r.wall_ms = batch_all ? ms / batch_all : 0;
  return out;
}

extern template std::vector<ProjectionResult> run<pick_place::Eval>(const std::vector<const TaskProblem<pick_place::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);
extern template std::vector<ProjectionResult> run<handover::Eval>(const std::vector<const TaskProblem<handover::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);
extern template std::vector<ProjectionResult> run<assembly::Eval>(const std::vector<const TaskProblem<assembly::Eval>*>& P, const std::vector<int>& instance,
                                                const std::vector<std::vector<double>>& seeds, const BatchedOptions& o,
                                                cudaStream_t stream, GpuProjectTimes* times, GpuProjectKernel kernel);

}  // namespace dgcs::cuda::projection_detail
