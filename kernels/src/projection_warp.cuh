// The batched projector's iteration with one warp per problem (projection_batched.cu runs it):
// the method of batched::project_one (core/projection/include/dgcs/projection/batched_projector.h,
// whose comment says what each step is and why) with the work spread over the warp's 32 lanes.
//
// Why not one thread per problem (the version before): a GPU thread runs a dependent chain of
// loads and FMAs at ~1/100 of a CPU core's speed, and a projection is such a chain (the n x n
// system: assembled, factored and solved up to 4 times a trial, ~100 trials). Measured on the
// H100: 8 seeds of one Pick-and-Place instance took 228 ms on the GPU against 2.8 ms on the CPU.
// Here the lanes share the linear algebra: the system's matrix (packed lower triangle) and the
// gradient live in shared memory; assembly runs over the (column, column) pairs of a block
// (assemble; or, from kGatherFromWarps warps, each entry gathered over its variable pair's blocks:
// assemble_gather),
// the Cholesky factorization is right-looking (the trailing update spread over the lanes), the
// triangular solves column-oriented; merit, activity, bounds and the trial point over rows or
// variables. The task's evaluation (the constraint template), ~90 % of a problem's cycles when
// lane 0 runs it alone (the phase clock, H100, 2026-12-25), runs in one of three ways (EvalMode):
// - kEvalCoop (kWarp, the default): every lane runs every block together, and the blocks' costly
//   searches (the nearest of the arm's 62 spheres to a box, of sphere pairs, of an object's
//   spheres and corners) are spread over the lanes through WarpLanes (block_lanes.h): candidate
//   i on lane i % 32, then a warp argmin. Lane 0 writes f and J (CoopSink); the other lanes get
//   a scratch row and no Jacobian. The serial scan's choices exactly; the values equal the serial
//   evaluation's up to rounding (99.7 % bit-equal: nvcc contracts a * b + c differently in this
//   code shape; GpuBatchedProjector.EvaluationOpMatchesTheCpuInEveryMode).
// - kEvalLane0 (kWarpSerialEval): lane 0 alone, the others wait (the version before).
// - kEvalDealt (kWarpLaneEval): every lane runs the template through a LaneSink (block_sinks.h),
//   which deals whole blocks to lanes; the blocks' code diverges, so the lanes take turns: no
//   faster than lane 0 alone (measured), kept as a check of the block protocol.
//
// Same decisions as project_one (the same Settings, tests, statuses and iteration counting);
// the arithmetic order differs in the merit's sum (a warp reduction), the factorization and the
// solves, so the two part where a decision sits within rounding of its threshold, as the CPU and
// GPU compilers' FMA contraction already made them (tests/gpu/test_gpu_batched_projector.cpp).
//
// The stop rule (BatchedOptions::stop_after_converged): at the top of each iteration lane 0 reads
// the call's converged count and the warp stops (kCancelled) once it reached the rule's K.
//
// Every lane holds the same scalars (w, mu, merit, violation, counters): they are computed from
// warp-reduced or broadcast values, so the control flow is warp-uniform.
#pragma once

#include <cuda_runtime.h>

#include <cmath>

#include "dgcs/projection/batched_projector.h"

namespace dgcs::cuda::warp {

constexpr unsigned kAll = 0xffffffffu;
constexpr int kLanes = 32;

__device__ __forceinline__ int tri(int i) { return i * (i + 1) / 2; }  // packed lower triangle: (i, j) at tri(i) + j

template <class T>
__device__ __forceinline__ T warp_sum(T v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(kAll, v, o);
  return v;
}
template <class T>
__device__ __forceinline__ T warp_max(T v) {
  for (int o = 16; o > 0; o >>= 1) {
    const T u = __shfl_xor_sync(kAll, v, o);
    v = u > v ? u : v;
  }
  return v;
}

// How a problem's evaluation uses the warp (see the top).
enum EvalMode { kEvalLane0 = 0, kEvalDealt = 1, kEvalCoop = 2 };

// The lanes of a warp for block_lanes.h's searches: every lane calls argmin / from together.
struct WarpLanes {
  int l;
  __device__ int lane() const { return l; }
  __device__ static constexpr int count() { return kLanes; }
  // The smallest (d, idx) over the lanes (ties: the smaller idx, then the lower lane); every lane
  // gets it; returns the lane that holds it.
  template <class T>
  __device__ int argmin(T& d, int& idx) const {
    int src = l;
    for (int o = 16; o > 0; o >>= 1) {
      const T d2 = __shfl_xor_sync(kAll, d, o);
      const int i2 = __shfl_xor_sync(kAll, idx, o), s2 = __shfl_xor_sync(kAll, src, o);
      if (d2 < d || (d2 == d && (i2 < idx || (i2 == idx && s2 < src)))) {
        d = d2;
        idx = i2;
        src = s2;
      }
    }
    return src;
  }
  template <class T>
  __device__ T from(T v, int src) const {
    return __shfl_sync(kAll, v, src);
  }
  template <class T>
  __device__ Vec3<T> from(const Vec3<T>& v, int src) const {
    return {__shfl_sync(kAll, v.x, src), __shfl_sync(kAll, v.y, src), __shfl_sync(kAll, v.z, src)};
  }
};

// The threads that work on one problem: a warp (W = 1) or a thread block of W warps (W = 2, 4, 8;
// BatchedOptions::gpu_warps_per_problem). The iteration's loops over rows, variables and pairs run
// over all of them; the evaluation's blocks are dealt to the warps (block b to warp b % W, its
// searches over that warp's lanes); syncs and reductions are the warp's or the block's. W = 1 is
// the warp kernel as it was. Every value is computed by the same operations in the same order
// whatever W: a block by its owner warp with the one-warp code, each entry of the assembly and of
// the factorization by one thread in the same order, the merit and the solves by warp 0 as one
// warp computes them. Only nvcc's contraction of a * b + c in the evaluation differs between the
// one-warp and the group kernels (H200: 0.1-0.7 % of f and J one rounding apart; 2, 4 and 8 warps
// agree), so a problem takes the one-warp steps up to rounding: the same status on every seed
// measured, the same certified counts (GpuBatchedProjector.WarpGroupsTakeTheOneWarpStepsUpToRounding).
// Why: a call's latency is its slowest problem's chain; a small batch
// (the first feasible sample: 16 seeds) leaves most SMs idle, and W warps shorten the chain (the
// evaluation's blocks in parallel, the factorization's trailing update over 32 W threads).
// Every thread of the group must make every call (block-uniform control flow).
constexpr int kMaxGroupWarps = 8;

template <int W>
struct Group {
  static_assert(W == 1 || W == 2 || W == 4 || W == 8, "warps per problem: 1, 2, 4 or 8");
  static constexpr int kWarps = W;
  static constexpr int kThreads = kLanes * W;
  int t;         // rank in the group: threadIdx.x
  double* red;   // W > 1: kMaxGroupWarps + 1 doubles of shared memory for the broadcasts
  __device__ int lane() const { return t & (kLanes - 1); }
  __device__ int warp() const { return t / kLanes; }
  __device__ void sync() const {
    if constexpr (W == 1) __syncwarp();
    else __syncthreads();
  }
  __device__ bool any(bool p) const {
    if constexpr (W == 1) return __any_sync(kAll, p);
    else return __syncthreads_or(p) != 0;
  }
  __device__ bool all(bool p) const {
    if constexpr (W == 1) return __all_sync(kAll, p);
    else return __syncthreads_and(p) != 0;
  }
  // thread 0's v, to every thread
  __device__ int broadcast0(int v) const {
    if constexpr (W == 1) {
      return __shfl_sync(kAll, v, 0);
    } else {
      int* r = reinterpret_cast<int*>(red + kMaxGroupWarps);
      __syncthreads();
      if (t == 0) *r = v;
      __syncthreads();
      const int out = *r;
      __syncthreads();
      return out;
    }
  }
};

// Phase-clock slots per problem: the phases, then the evaluation's blocks (CoopSink::tick; the
// last slot also takes any block past it).
constexpr int kBlockSlots = 128;
enum Phase { kPhaseEval, kPhaseAssemble, kPhaseFactor, kPhaseSolve, kPhaseActive, kPhaseTotal, kPhases };
constexpr int kProfileSlots = kPhases + kBlockSlots;

// The sink of kEvalCoop: every lane counts every block (as LaneSink does, so row, nnz and nb end
// at the totals on every lane) and enters every block it owns (block b belongs to warp b % nw of
// the group: all blocks with one warp); lane 0 of the owner gets the block's f and J in
// ArraySink's layout and records the block table, its other lanes a scratch f (kScratchRows) and
// no Jacobian, the other warps nullptr (the template skips the block). A block of more rows, or
// past the capacities, is skipped by every lane and sets `overflow` (the caller's layout check
// then fails the problem).
template <class T, class Vars>
struct CoopSink {
  static constexpr int kScratchRows = 16;
  T* f;
  T* J;
  int* brow;
  int* brows;
  int* bmask;
  int m_cap, nnz_cap, b_cap;
  int lane;
  int wi, nw;  // this warp's index in the group, the group's warps
  int row = 0, nnz = 0, nb = 0;
  bool overflow = false;
  T scratch[kScratchRows];
  long long* prof = nullptr;  // the phase clock's block slots (kBlockSlots), lane 0 of warp 0; null: off
  long long t = 0;
  __device__ WarpLanes lanes() const { return {lane}; }
  // slot 0: from the evaluation's start to block 0; slot 1 + b: block b to the next block's start
  // (what the template computes between blocks, such as the kinematics, goes to the block before;
  // with several warps, warp 0's view: a block it skips costs it ~nothing)
  __device__ void tick(int slot) {
    if (!prof || lane != 0 || wi != 0) return;
    const long long now = clock64();
    prof[slot < kBlockSlots ? slot : kBlockSlots - 1] += now - t;
    t = now;
  }
  __device__ T* begin(int, int, int rows, int var_mask, T*& Jout) {
    const int vals = rows * blocks::block_cols<Vars>(var_mask);
    tick(nb);
    const int b = nb++, r0 = row, j0 = nnz;
    row += rows;
    nnz += vals;
    Jout = nullptr;
    if (row > m_cap || nnz > nnz_cap || nb > b_cap || rows > kScratchRows) {
      overflow = true;
      return nullptr;
    }
    if (b % nw != wi) return nullptr;
    if (lane != 0) return scratch;
    brow[b] = r0;
    brows[b] = rows;
    bmask[b] = var_mask;
    if (J) {
      Jout = J + j0;
      for (int i = 0; i < vals; ++i) Jout[i] = T(0);
    }
    return f + r0;
  }
};

// One evaluation of the task at `at` by the group in `eval_mode`: f (m) and J (nnz) in
// ArraySink's layout, and the block table (brow, brows, bmask: B entries). Every thread calls it
// and gets the same answer: true when the template emitted exactly m rows, nnz values and B
// blocks (false, group-uniform, otherwise, or for an unknown mode). With W > 1 only kEvalCoop
// (the blocks dealt to the warps); the other modes are the one-warp baselines.
template <class Eval, class T, int W>
__device__ bool evaluate(const typename Eval::template Params<T>& params, const T* at, T* fo, T* jo, int* brow, int* brows,
                         int* bmask, int m, int nnz, int B, const Group<W>& grp, int eval_mode,
                         long long* block_cycles = nullptr) {
  using Vars = typename Eval::Vars;
  const int lane = grp.lane();
  grp.sync();
  bool ok = eval_mode == kEvalCoop || (W == 1 && (eval_mode == kEvalLane0 || eval_mode == kEvalDealt));
  if (ok && eval_mode == kEvalCoop) {
    CoopSink<T, Vars> sink{fo, jo, brow, brows, bmask, m, nnz, B, lane, grp.warp(), W};
    sink.prof = block_cycles;
    if (block_cycles && grp.t == 0) sink.t = clock64();
    Eval::evaluate(params, at, sink);
    sink.tick(sink.nb);
    ok = !sink.overflow && sink.row == m && sink.nnz == nnz && sink.nb == B;
  } else if constexpr (W == 1) {
    if (ok && (eval_mode == kEvalDealt || lane == 0)) {
      const int lanes = eval_mode == kEvalDealt ? kLanes : 1;
      blocks::LaneSink<T, Vars> sink{fo, jo, brow, brows, bmask, m, nnz, B, lane, lanes};
      Eval::evaluate(params, at, sink);
      ok = !sink.overflow && sink.row == m && sink.nnz == nnz && sink.nb == B;
    }
  }
  ok = grp.all(ok);
  grp.sync();
  return ok;
}

// Shared memory of one problem: the packed matrix and two n-vectors, sized for double.
__host__ __device__ constexpr int shared_bytes(int n) { return int(sizeof(double)) * (n * (n + 1) / 2 + 2 * n); }

// Global work of one problem (values of T, sized as doubles by the host so one buffer serves the
// float pass and the double polish), ints and m flags.
__host__ __device__ constexpr long work_reals(int n, int m, int nnz, int stall_iterations) {
  return 2L * m + 2L * nnz + n + (stall_iterations + 1);
}
// pair_items: the most (variable pair, block) entries of the assembly's lists (pair_items below).
__host__ __device__ constexpr long work_ints(int n, int nnz, int blocks, int var_count, int pair_items) {
  return 6L * blocks + n + nnz + (long(var_count) * (var_count + 1) / 2 + 1) + 5L * pair_items;
}
// The assembly's list entries of a problem: its blocks' variable pairs (v1 >= v2 both in a block).
template <class Vars>
__host__ __device__ constexpr int pair_items_of_mask(int mask) {
  int k = 0;
  for (int v = 0; v < Vars::kCount; ++v) k += (mask >> v) & 1;
  return k * (k + 1) / 2;
}

// Phase clock (opt-in, for profiling): per problem, the SM cycles spent in each phase of the
// iteration, summed over the float pass and the polish; acc null: nothing is read or written.
struct PhaseClock {
  long long* acc;  // kPhases counters of this problem, written by thread 0; null: off
  int t;
  long long t0 = 0;
  __device__ void start() {
    if (acc) t0 = clock64();
  }
  __device__ void stop(int phase) {
    if (acc && t == 0) acc[phase] += clock64() - t0;
  }
};

template <class T>
struct Work {
  T* reals;
  int* ints;
  unsigned char* flags;
  T* shared;           // shared_bytes(n)
  int pair_items_cap;  // the ints hold this many pair-list entries (work_ints' pair_items)
};

// merit and max violation as batched::detail::merit, reduced over warp 0's lanes (the other warps
// of a group get warp 0's values: the same sum in the same order whatever W); false on NaN / Inf.
template <class T, int W>
__device__ bool merit(const T* f, const unsigned char* ineq, int m, T* mer, T* viol, const Group<W>& grp) {
  T s = 0, v = 0;
  bool finite = true;
  if (grp.warp() == 0) {
    for (int i = grp.lane(); i < m; i += kLanes) {
      const T fi = f[i];
      if (!isfinite(fi)) finite = false;
      const T e = ineq[i] ? (fi > 0 ? fi : T(0)) : (fi < 0 ? -fi : fi);
      s += e * e;
      v = e > v ? e : v;
    }
    finite = __all_sync(kAll, finite);
    s = warp_sum(s);
    v = warp_max(v);
  }
  if constexpr (W == 1) {
    *mer = s;
    *viol = v;
    return finite;
  } else {
    T* r = reinterpret_cast<T*>(grp.red);
    __syncthreads();
    if (grp.t == 0) {
      r[0] = s;
      r[1] = v;
      r[2] = finite ? T(1) : T(0);
    }
    __syncthreads();
    *mer = r[0];
    *viol = r[1];
    finite = r[2] != T(0);
    __syncthreads();
    return finite;
  }
}

// In-place Cholesky of the packed lower triangle A (n x n); false (group-uniform) when not
// positive. Each entry is updated by one thread per column step, in the same order whatever W:
// the same bits for every group size.
template <class T, int W>
__device__ bool cholesky(T* A, int n, const Group<W>& grp) {
  constexpr int NT = Group<W>::kThreads;
  const int t = grp.t;
  for (int j = 0; j < n; ++j) {
    grp.sync();
    const T d = A[tri(j) + j];
    if (!(d > 0) || !isfinite(d)) return false;
    const T l = sqrt(d), il = T(1) / l;
    grp.sync();
    if (t == 0) A[tri(j) + j] = l;
    for (int i = j + 1 + t; i < n; i += NT) A[tri(i) + j] *= il;
    grp.sync();
    // Trailing update A(i, k) -= L(i, j) L(k, j), j < k <= i: the pairs (ii, kk), kk <= ii < r,
    // numbered p = tri(ii) + kk and dealt to the threads.
    const int r = n - j - 1, P = r * (r + 1) / 2;
    int ii = 0, kk = t;
    while (ii < r && kk > ii) {
      kk -= ii + 1;
      ++ii;
    }
    for (int p = t; p < P; p += NT) {
      const int i = j + 1 + ii, k = j + 1 + kk;
      A[tri(i) + k] -= A[tri(i) + j] * A[tri(k) + j];
      kk += NT;
      while (ii < r && kk > ii) {
        kk -= ii + 1;
        ++ii;
      }
    }
  }
  grp.sync();
  return true;
}

// Solves L L^T x = b in place (b -> x), L packed; b in shared or global memory; one warp's lanes.
template <class T>
__device__ void cholesky_solve(const T* L, int n, T* b, int lane) {
  for (int i = 0; i < n; ++i) {
    __syncwarp();
    const T bi = b[i] / L[tri(i) + i];
    __syncwarp();
    if (lane == 0) b[i] = bi;
    for (int k = i + 1 + lane; k < n; k += kLanes) b[k] -= L[tri(k) + i] * bi;
  }
  for (int i = n - 1; i >= 0; --i) {
    __syncwarp();
    const T bi = b[i] / L[tri(i) + i];
    __syncwarp();
    if (lane == 0) b[i] = bi;
    for (int k = lane; k < i; k += kLanes) b[k] -= L[tri(i) + k] * bi;
  }
  __syncwarp();
}

// The solve by the group's warp 0 (n <= 62: a second warp would only add block syncs), the
// others wait at the group's sync.
template <class T, int W>
__device__ void cholesky_solve(const T* L, int n, T* b, const Group<W>& grp) {
  grp.sync();
  if (grp.warp() == 0) cholesky_solve(L, n, b, grp.lane());
  grp.sync();
}

// The per-block tables the evaluation does not change (made once, after the first evaluation):
// bcols[b] its columns, bjo[b] its first Jacobian value, coff[b] its first entry in cmap, which
// holds the x index of each of its columns. And the assembly's lists: for each variable pair
// (v1 >= v2, list tri(v1) + v2), the blocks that hold both, in block order, each entry five ints
// (first row, rows, columns, the Jacobian index of v1's first column in row 0, of v2's); pstart
// (pairs + 1) the lists' starts. false (group-uniform) when the lists need more than cap entries.
template <class Vars, int W>
__device__ bool block_tables(int blocks, const int* brow, const int* bmask, const int* brows, int* bcols, int* bjo, int* coff,
                             int* cmap, int* pstart, int* items, int cap, const Group<W>& grp) {
  constexpr int NT = Group<W>::kThreads, V = Vars::kCount, P = V * (V + 1) / 2;
  grp.sync();
  if (grp.t == 0) {
    int jo = 0, co = 0;
    for (int b = 0; b < blocks; ++b) {
      int cols = 0;
      for (int v = 0; v < Vars::kCount; ++v)
        if (bmask[b] & (1 << v))
          for (int k = 0; k < Vars::size(v); ++k) cmap[co + cols++] = Vars::offset(v) + k;
      bcols[b] = cols;
      bjo[b] = jo;
      coff[b] = co;
      jo += brows[b] * cols;
      co += cols;
    }
  }
  // the lists: count per pair, thread 0's prefix sum, then each pair's list filled in block order
  for (int pv = grp.t; pv < P; pv += NT) {
    int v1 = 0;
    while (tri(v1 + 1) <= pv) ++v1;
    const int v2 = pv - tri(v1), both = (1 << v1) | (1 << v2);
    int c = 0;
    for (int b = 0; b < blocks; ++b) c += (bmask[b] & both) == both;
    pstart[pv + 1] = c;
  }
  grp.sync();
  if (grp.t == 0) {
    pstart[0] = 0;
    for (int pv = 0; pv < P; ++pv) pstart[pv + 1] += pstart[pv];
  }
  grp.sync();
  const bool fits = pstart[P] <= cap;
  if (fits)
    for (int pv = grp.t; pv < P; pv += NT) {
      int v1 = 0;
      while (tri(v1 + 1) <= pv) ++v1;
      const int v2 = pv - tri(v1), both = (1 << v1) | (1 << v2);
      int q = pstart[pv];
      for (int b = 0; b < blocks; ++b) {
        const int mask = bmask[b];
        if ((mask & both) != both) continue;
        int* it = items + 5 * q++;
        it[0] = brow[b];
        it[1] = brows[b];
        it[2] = bcols[b];
        it[3] = bjo[b] + Vars::col(mask, v1);
        it[4] = bjo[b] + Vars::col(mask, v2);
      }
    }
  grp.sync();
  return fits;
}

// The variable that x index j belongs to.
template <class Vars>
__device__ __forceinline__ int var_of(int j) {
  int v = 0;
  while (v + 1 < Vars::kCount && j >= Vars::offset(v + 1)) ++v;
  return v;
}

// H = J_A^T J_A into the packed C, g = J_A^T r, by gathering: each thread owns entries and sums,
// for each, the rows of the blocks that hold both its columns (the pair lists of block_tables),
// blocks in order, rows in order, from 0: the very additions of batched::detail::assemble and of
// the scatter form below in the very order (the same bits), with no barrier per block. Measured
// against the scatter form: docs/projection-speed.md (the gathered assembly).
template <class Vars, class T, int W>
__device__ void assemble_gather(const int* pstart, const int* items, const T* jv, const T* f, const unsigned char* ineq,
                                const unsigned char* act, T ineq_target, T* C, T* g, int n, const Group<W>& grp) {
  constexpr int NT = Group<W>::kThreads;
  const int t = grp.t;
  int j1 = 0, j2 = t;
  while (j1 < n && j2 > j1) {
    j2 -= j1 + 1;
    ++j1;
  }
  for (int e = t; e < tri(n); e += NT) {
    const int v1 = var_of<Vars>(j1), v2 = var_of<Vars>(j2);
    const int k1 = j1 - Vars::offset(v1), k2 = j2 - Vars::offset(v2), pv = tri(v1) + v2;
    T acc = T(0);
    for (int q = pstart[pv], qe = pstart[pv + 1]; q < qe; ++q) {
      const int* it = items + 5 * q;
      const int row0 = it[0], rows = it[1], cols = it[2];
      const T* J1 = jv + it[3] + k1;
      const T* J2 = jv + it[4] + k2;
      for (int i = 0; i < rows; ++i) {
        if (!act[row0 + i]) continue;
        const T a = J1[i * cols];
        if (a == T(0)) continue;
        acc += a * J2[i * cols];
      }
    }
    C[e] = acc;
    j2 += NT;
    while (j1 < n && j2 > j1) {
      j2 -= j1 + 1;
      ++j1;
    }
  }
  for (int j = t; j < n; j += NT) {
    const int v = var_of<Vars>(j), k = j - Vars::offset(v), pv = tri(v) + v;
    T acc = T(0);
    for (int q = pstart[pv], qe = pstart[pv + 1]; q < qe; ++q) {
      const int* it = items + 5 * q;
      const int row0 = it[0], rows = it[1], cols = it[2];
      const T* Jc = jv + it[3] + k;
      for (int i = 0; i < rows; ++i) {
        const int row = row0 + i;
        if (!act[row]) continue;
        const T a = Jc[i * cols];
        if (a == T(0)) continue;
        acc += a * (ineq[row] ? f[row] + ineq_target : f[row]);
      }
    }
    g[j] = acc;
  }
  grp.sync();
}

// H = J_A^T J_A into the packed C (zeroed first), g = J_A^T r; as batched::detail::assemble,
// each entry's sum in the same order (blocks, then rows), one thread per (column, column) pair
// of each block in turn, a barrier between blocks: the scatter form, the kernel's assembly
// before assemble_gather (kept as its reference: GpuBatchedProjector's gathered-assembly test).
template <class T, int W>
__device__ void assemble(int blocks, const int* brow, const int* brows, const int* bcols, const int* bjo, const int* coff,
                         const int* cmap, const T* jv, const T* f, const unsigned char* ineq, const unsigned char* act, T ineq_target, T* C,
                         T* g, int n, const Group<W>& grp) {
  constexpr int NT = Group<W>::kThreads;
  const int t = grp.t;
  for (int i = t; i < tri(n); i += NT) C[i] = T(0);
  for (int i = t; i < n; i += NT) g[i] = T(0);
  for (int b = 0; b < blocks; ++b) {
    grp.sync();
    const int cols = bcols[b], rows = brows[b], row0 = brow[b], P = cols * (cols + 1) / 2;
    const T* Jb = jv + bjo[b];
    const int* cm = cmap + coff[b];
    int c1 = 0, c2 = t;
    while (c1 < cols && c2 > c1) {
      c2 -= c1 + 1;
      ++c1;
    }
    for (int p = t; p < P; p += NT) {
      const int j1 = cm[c1], j2 = cm[c2];
      T* e = &C[tri(j1) + j2];
      for (int i = 0; i < rows; ++i) {
        if (!act[row0 + i]) continue;
        const T a = Jb[i * cols + c1];
        if (a == T(0)) continue;
        *e += a * Jb[i * cols + c2];
      }
      c2 += NT;
      while (c1 < cols && c2 > c1) {
        c2 -= c1 + 1;
        ++c1;
      }
    }
    for (int c = t; c < cols; c += NT) {
      T* e = &g[cm[c]];
      for (int i = 0; i < rows; ++i) {
        const int row = row0 + i;
        if (!act[row]) continue;
        const T a = Jb[i * cols + c];
        if (a == T(0)) continue;
        *e += a * (ineq[row] ? f[row] + ineq_target : f[row]);
      }
    }
  }
  grp.sync();
}

// As batched::detail::activate_predicted, a thread per block; group-uniform result.
template <class T, int W>
__device__ bool activate_predicted(int blocks, const int* brow, const int* brows, const int* bcols, const int* bjo, const int* coff,
                                   const int* cmap, const T* jv, const T* f, const T* dx, unsigned char* act,
                                   const Group<W>& grp) {
  bool any = false;
  for (int b = grp.t; b < blocks; b += Group<W>::kThreads) {
    const int cols = bcols[b];
    const T* Jb = jv + bjo[b];
    const int* cm = cmap + coff[b];
    for (int i = 0; i < brows[b]; ++i) {
      const int row = brow[b] + i;
      if (act[row]) continue;
      T p = f[row];
      for (int c = 0; c < cols; ++c) p += Jb[i * cols + c] * dx[cm[c]];
      if (p > 0) {
        act[row] = 1;
        any = true;
      }
    }
  }
  any = grp.any(any);
  grp.sync();
  return any;
}

// project_one with a group of W warps: the same arguments (x and seed in global memory, n values
// each), the same return value; every thread returns the same. eval_mode: an EvalMode (the same
// bits in each; W > 1: kEvalCoop only).
template <class Eval, class T, int W>
__device__ int project_one(const typename Eval::template Params<T>& params, const batched::Layout<T>& L, const T* seed, T* x,
                           const batched::Settings<T>& S, Work<T> work, int* iterations, T* violation, const Group<W>& grp,
                           int eval_mode, long long* phase_cycles = nullptr, const int* stop_count = nullptr,
                           int stop_after = 0, bool gather = true) {
  using Vars = typename Eval::Vars;
  constexpr int NT = Group<W>::kThreads;
  const int t = grp.t;
  const int n = L.n, m = L.m, nnz = L.nnz, B = L.blocks, K = S.stall_iterations > 0 ? S.stall_iterations : 0;
  T* f = work.reals;
  T* ft = f + m;
  T* jv = ft + m;
  T* jvt = jv + nnz;
  T* xt = jvt + nnz;
  T* hist = xt + n;  // K + 1, written by thread 0
  int* brow = work.ints;
  int* brows = brow + B;
  int* bmask = brows + B;
  int* bcols = bmask + B;
  int* bjo = bcols + B;
  int* coff = bjo + B;
  int* held = coff + B;  // n
  int* cmap = held + n;  // the blocks' columns: at most nnz
  int* pstart = cmap + nnz;  // the assembly's pair lists (block_tables)
  int* items = pstart + Vars::kCount * (Vars::kCount + 1) / 2 + 1;
  unsigned char* act = work.flags;
  T* C = work.shared;  // tri(n)
  T* g = C + tri(n);   // n
  T* dx = g + n;       // n
  // The evaluation (EvalMode): kEvalCoop every lane through a CoopSink (the blocks dealt to the
  // group's warps); kEvalDealt every lane through a LaneSink (block b to lane b % 32; the owners
  // write the block table); kEvalLane0 lane 0 through a LaneSink of one lane.
  PhaseClock clk{phase_cycles, t};
  auto eval = [&](const T* at, T* fo, T* jo) -> bool {
    grp.sync();
    clk.start();
    const bool ok = evaluate<Eval, T, W>(params, at, fo, jo, brow, brows, bmask, m, nnz, B, grp, eval_mode,
                                         phase_cycles ? phase_cycles + kPhases : nullptr);
    clk.stop(kPhaseEval);
    return ok;
  };

  for (int i = t; i < n; i += NT) x[i] = batched::detail::clamp(seed[i], L.lower[i], L.upper[i]);
  *iterations = 0;
  *violation = T(INFINITY);
  if (eval_mode != kEvalCoop && (W > 1 || (eval_mode != kEvalLane0 && eval_mode != kEvalDealt)))
    return batched::kLayoutMismatch;  // never a skipped evaluation
  if (!eval(x, f, jv)) return batched::kLayoutMismatch;
  if (!block_tables<Vars>(B, brow, bmask, brows, bcols, bjo, coff, cmap, pstart, items, work.pair_items_cap, grp))
    return batched::kLayoutMismatch;
  T mer = 0, viol = 0;
  if (!merit(f, L.row_ineq, m, &mer, &viol, grp)) return batched::kNonFinite;
  *violation = viol;
  T w = S.seed_pull, mu = S.mu0, best = viol;
  for (int it = 0;; ++it) {
    if (viol <= S.tol) return batched::kConverged;
    if (it >= S.max_iter) return batched::kMaxIter;
    if (stop_count) {  // the call's stop rule: enough problems converged elsewhere
      int c = 0;
      if (t == 0) c = *static_cast<const volatile int*>(stop_count);
      if (grp.broadcast0(c) >= stop_after) return batched::kCancelled;
    }
    best = viol < best ? viol : best;
    if (K > 0) {
      grp.sync();
      if (t == 0) hist[it % (K + 1)] = best;
      grp.sync();
      if (it >= K && best > S.stall_factor * hist[(it - K) % (K + 1)] && viol > S.stall_floor) return batched::kStalled;
    }
    bool accepted = false;
    while (!accepted) {
      ++*iterations;
      for (int i = t; i < m; i += NT) act[i] = !L.row_ineq[i] || f[i] > -S.ineq_target;
      for (int i = t; i < n; i += NT) held[i] = 0;
      grp.sync();
      bool ok = true;
      for (int pass = 0; pass < 4 && ok; ++pass) {
        clk.start();
        if (gather) assemble_gather<Vars>(pstart, items, jv, f, L.row_ineq, act, S.ineq_target, C, g, n, grp);
        else assemble(B, brow, brows, bcols, bjo, coff, cmap, jv, f, L.row_ineq, act, S.ineq_target, C, g, n, grp);
        for (int i = t; i < n; i += NT) g[i] += w * (x[i] - seed[i]);
        // the system's matrix in place: held rows and columns the identity, w + mu on the diagonal
        for (int i = 0; i < n; ++i)
          for (int j = t; j <= i; j += NT) {
            T& c = C[tri(i) + j];
            if (held[i] || held[j]) c = i == j ? T(1) : T(0);
            else if (i == j) c += w + mu;
          }
        grp.sync();
        clk.stop(kPhaseAssemble);
        clk.start();
        ok = cholesky(C, n, grp);
        clk.stop(kPhaseFactor);
        if (!ok) break;
        clk.start();
        for (int i = t; i < n; i += NT) dx[i] = held[i] ? T(0) : -g[i];
        cholesky_solve(C, n, dx, grp);
        clk.stop(kPhaseSolve);
        clk.start();
        bool more = false;
        for (int i = t; i < n; i += NT)
          if (!held[i] && ((x[i] <= L.lower[i] && dx[i] < 0) || (x[i] >= L.upper[i] && dx[i] > 0))) {
            held[i] = 1;
            more = true;
          }
        more = grp.any(more);
        grp.sync();
        if (pass < 3) more |= activate_predicted(B, brow, brows, bcols, bjo, coff, cmap, jv, f, dx, act, grp);
        clk.stop(kPhaseActive);
        if (!more) break;
      }
      T mer_t = 0, viol_t = 0;
      if (ok) {
        for (int i = t; i < n; i += NT) xt[i] = batched::detail::clamp(x[i] + dx[i], L.lower[i], L.upper[i]);
        if (!eval(xt, ft, jvt)) return batched::kLayoutMismatch;
        ok = merit(ft, L.row_ineq, m, &mer_t, &viol_t, grp) && mer_t < mer;
      }
      if (ok) {
        accepted = true;
        for (int i = t; i < n; i += NT) x[i] = xt[i];
        grp.sync();
        T* s = f;
        f = ft;
        ft = s;
        s = jv;
        jv = jvt;
        jvt = s;
        mer = mer_t;
        viol = viol_t;
        *violation = viol;
        mu = mu / 3 > S.mu_min ? mu / 3 : S.mu_min;
      } else {
        mu *= 4;
        if (mu > S.mu_max) return batched::kStalled;
        if (*iterations >= 4 * S.max_iter) return batched::kMaxIter;
      }
    }
    w *= S.seed_pull_decay;
  }
}

// batched::project_seed with a group: float pass, then the double polish (same hand-over rules).
// ws: the problem's shared memory; the float pass and the polish share wd's global memory.
template <class Eval, int W>
__device__ int project_seed(const typename Eval::template Params<float>& pf, const typename Eval::template Params<double>& pd,
                            const batched::Layout<float>& Lf, const batched::Layout<double>& Ld, const double* seed,
                            bool use_float, const batched::Settings<float>& sf, const batched::Settings<double>& sd,
                            const batched::Settings<double>& sp, Work<float> wf, Work<double> wd, float* fseed, float* fx,
                            double* dseed, double* x, int* iterations, const Group<W>& grp, int eval_mode,
                            long long* phase_cycles = nullptr, const int* stop_count = nullptr, int stop_after = 0,
                            bool gather = true) {
  constexpr int NT = Group<W>::kThreads;
  const int n = Ld.n, t = grp.t;
  double viol = 0;
  *iterations = 0;
  if (!use_float)
    return project_one<Eval, double, W>(pd, Ld, seed, x, sd, wd, iterations, &viol, grp, eval_mode, phase_cycles,
                                        stop_count, stop_after, gather);
  for (int k = t; k < n; k += NT) fseed[k] = float(seed[k]);
  grp.sync();
  float vf = 0;
  const int sfl = project_one<Eval, float, W>(pf, Lf, fseed, fx, sf, wf, iterations, &vf, grp, eval_mode, phase_cycles,
                                              stop_count, stop_after, gather);
  grp.sync();
  for (int k = t; k < n; k += NT) dseed[k] = double(fx[k]);
  grp.sync();
  if (sfl == batched::kStalled || sfl == batched::kNonFinite || sfl == batched::kCancelled) {
    for (int k = t; k < n; k += NT) x[k] = dseed[k];
    grp.sync();
    return sfl;
  }
  int it2 = 0;
  const int st = project_one<Eval, double, W>(pd, Ld, dseed, x, sp, wd, &it2, &viol, grp, eval_mode, phase_cycles,
                                              stop_count, stop_after, gather);
  *iterations += it2;
  return st;
}

}  // namespace dgcs::cuda::warp
