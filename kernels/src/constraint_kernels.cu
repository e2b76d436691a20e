// Batched constraint evaluation on the GPU for every task: one generic kernel per task
// description (block_sinks.h: Eval with Vars, Params<T>, evaluate<T, Sink>), one thread per
// sample, running the very template the CPU reference runs. Instantiated for pick-place,
// handover and assembly.
//   evaluate_kernel<Eval>:  phi and J into global memory (an ArraySink), Backend::evaluate_batch.
//   violation_kernel<Eval>: the analytic term of eq. (6), sq = ||S phi||^2 and 2 J^T S^2 phi
//                           (ProblemBatch), through a sink that folds each block as it is
//                           emitted: only one block's f and J live per thread, never all of J.
#include <cuda_runtime.h>

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "dgcs/cuda/cuda_backend.h"
#include "dgcs/cuda/device.h"
#include "dgcs/problem/assembly_problem.h"
#include "dgcs/problem/handover_problem.h"
#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/problem/with_task.h"

namespace dgcs::cuda {

namespace {

constexpr int kThreads = 64;  // the per-thread state (kinematics of several keyframes) is large: small blocks

// One block of an instance, as the analytic-term kernel needs it.
struct BlockRow {
  int rows;
  int var_mask;
  int ineq;     // 1: inequality rows enter as max(0, phi)
  float scale;  // s of the rows (1 with BatchOptions::unit_scales)
};

// One column's bound row of an instance (BatchOptions::bound_weights; core's bound_violation_sq in float).
struct BoundCol {
  float lower, upper, scale;  // scale 0: no row
  int angle;                  // 1: compared as the value 2 pi k away nearest the bounds' middle
};

template <class Eval>
__global__ void evaluate_kernel(const typename Eval::template Params<float>* __restrict__ params,  // 1
                                const float* __restrict__ X,                                      // batch x n
                                int batch, int m, int nnz,
                                float* __restrict__ F,   // batch x m
                                float* __restrict__ J) { // batch x nnz or null
  using Vars = typename Eval::Vars;
  constexpr int n = Vars::kNumX;
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= batch) return;
  float x[n];
  for (int i = 0; i < n; ++i) x[i] = X[size_t(b) * n + i];
  blocks::ArraySink<float, Vars> sink{F + size_t(b) * m, J ? J + size_t(b) * nnz : nullptr};
  Eval::evaluate(*params, x, sink);
}

// Folds every block into sq and grad when the next one begins (and at the end: fold()).
template <class Eval>
struct FoldSink {
  using Vars = typename Eval::Vars;
  const BlockRow* blocks;  // this instance's blocks, in evaluation order
  int n_blocks;
  float* grad;             // n values (thread-local), or nullptr: values only
  int next = 0;
  bool bad = false;        // the template emitted a block the table does not hold
  bool open = false;
  int rows = 0, mask = 0, ineq = 0;
  float scale = 1;
  float sq = 0;
  float f[kMaxBlockRows];
  float J[kMaxBlockValues];

  __device__ float* begin(int, int, int rows_, int var_mask, float*& Jout) {
    fold();
    const int cols = Vars::cols(var_mask);
    if (rows_ > kMaxBlockRows || rows_ * cols > kMaxBlockValues) __trap();  // prepare() refuses such blocks
    if (next >= n_blocks || blocks[next].rows != rows_ || blocks[next].var_mask != var_mask) {
      bad = true;
      ineq = 0;
      scale = 1;
    } else {
      ineq = blocks[next].ineq;
      scale = blocks[next].scale;
    }
    ++next;
    rows = rows_;
    mask = var_mask;
    open = true;
    if (grad) {
      for (int i = 0; i < rows_ * cols; ++i) J[i] = 0.f;
      Jout = J;
    } else {
      Jout = nullptr;
    }
    return f;
  }

  // sq += (s phi_r)^2 for each row; grad[col] += 2 s^2 phi_r J_r,col over the block's columns
  // (the CPU's order: rows, then the block's variables ascending, then their components).
  __device__ void fold() {
    if (!open) return;
    open = false;
    const int cols = Vars::cols(mask);
    for (int r = 0; r < rows; ++r) {
      float phi = f[r];
      if (ineq) phi = phi > 0.f ? phi : 0.f;  // max(0, phi); NaN -> 0 as std::max(0.0, NaN)
      const float v = scale * phi;
      sq += v * v;
      if (!grad) continue;
      const float w = 2.f * (scale * scale * phi);
      int c = 0;
      for (int var = 0; var < Vars::kCount; ++var) {
        if (!(mask & (1 << var))) continue;
        const int o = Vars::offset(var), s = Vars::size(var);
        for (int k = 0; k < s; ++k, ++c) grad[o + k] += w * J[r * cols + c];
      }
    }
  }
};

template <class Eval>
__global__ void violation_kernel(const typename Eval::template Params<float>* __restrict__ params,  // instances
                                 const BlockRow* __restrict__ block_rows,  // all instances' blocks
                                 const int* __restrict__ block_begin,      // instances + 1
                                 int instances,
                                 const float* __restrict__ X,              // batch x n
                                 const int* __restrict__ instance,         // batch
                                 int batch,
                                 float* __restrict__ sq,                   // batch
                                 float* __restrict__ grad,                 // batch x n or null
                                 const BoundCol* __restrict__ bounds) {    // instances x n or null
  using Vars = typename Eval::Vars;
  constexpr int n = Vars::kNumX;
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= batch) return;
  const int i = instance[b];
  if (i < 0 || i >= instances) {  // no silent answer: NaN in the row
    sq[b] = NAN;
    if (grad)
      for (int k = 0; k < n; ++k) grad[size_t(b) * n + k] = NAN;
    return;
  }
  float x[n], g[n];
  for (int k = 0; k < n; ++k) {
    x[k] = X[size_t(b) * n + k];
    g[k] = 0.f;
  }
  FoldSink<Eval> sink;
  sink.blocks = block_rows + block_begin[i];
  sink.n_blocks = block_begin[i + 1] - block_begin[i];
  sink.grad = grad ? g : nullptr;
  Eval::evaluate(params[i], x, sink);
  sink.fold();
  const bool ok = !sink.bad && sink.next == sink.n_blocks;
  if (bounds)
    for (int k = 0; k < n; ++k) {
      const BoundCol c = bounds[size_t(i) * n + k];
      if (c.scale == 0.f) continue;
      float xk = x[k];
      if (c.angle) xk = angle_nearest(xk, 0.5f * (c.lower + c.upper));
      float v = 0.f, dv = 0.f;
      if (xk < c.lower) v = c.lower - xk, dv = -1.f;
      else if (xk > c.upper) v = xk - c.upper, dv = 1.f;
      else if (!(xk == xk)) v = xk;
      sink.sq += (c.scale * v) * (c.scale * v);
      if (grad && dv != 0.f) g[k] += 2.f * c.scale * c.scale * v * dv;
    }
  sq[b] = ok ? sink.sq : NAN;
  if (grad)
    for (int k = 0; k < n; ++k) grad[size_t(b) * n + k] = ok ? g[k] : NAN;
}

template <class Eval>
class CudaProblemBatch final : public ProblemBatch {
 public:
  using ParamsF = typename Eval::template Params<float>;

  CudaProblemBatch(const std::vector<const Problem*>& problems, const BatchOptions& options)
      : instances_(int(problems.size())), unit_(options.unit_scales) {
    std::vector<ParamsF> params;
    std::vector<BlockRow> rows;
    std::vector<int> begin{0};
    std::vector<BoundCol> bounds;  // empty: no instance has bound rows
    std::vector<BoundColumns> bcs;
    bool any_bounds = false;
    for (size_t i = 0; i < problems.size(); ++i) {
      const auto* p = dynamic_cast<const TaskProblem<Eval>*>(problems[i]);
      if (!p) throw Error("cuda backend: prepare: problem " + std::to_string(i) + " (" + problems[i]->task() +
                          ") is not of the batch's task");
      params.push_back(p->params_float());
      for (const BlockInfo& b : p->blocks()) {
        if (b.rows > kMaxBlockRows || b.rows * b.cols > kMaxBlockValues)
          throw Error("cuda backend: prepare: block " + b.name + " of problem " + std::to_string(i) + " has " +
                      std::to_string(b.rows) + " x " + std::to_string(b.cols) + " Jacobian values, the kernel holds at most " +
                      std::to_string(kMaxBlockRows) + " rows and " + std::to_string(kMaxBlockValues) + " values");
        int mask = 0;
        for (int v : b.vars) mask |= 1 << v;
        const double w = options.block_weight ? options.block_weight(b) : 1.0;
        if (!(w >= 0 && w < 1e30))
          throw Error("cuda backend: prepare: block_weight of " + b.name + " must be finite and >= 0");
        rows.push_back({b.rows, mask, b.type == ConstraintType::kInequality ? 1 : 0, float((unit_ ? 1.0 : b.scale) * w)});
      }
      begin.push_back(int(rows.size()));
      bcs.push_back(bound_columns(*problems[i], options));
      any_bounds = any_bounds || bcs.back().any;
    }
    if (any_bounds)  // every instance's columns (scale 0: no row), instance i at i * n
      for (size_t i = 0; i < problems.size(); ++i)
        for (int k = 0; k < Eval::Vars::kNumX; ++k)
          bounds.push_back({float(problems[i]->lower()[size_t(k)]), float(problems[i]->upper()[size_t(k)]),
                            float(bcs[i].scale[size_t(k)]), int(bcs[i].angle[size_t(k)])});
    if (!bounds.empty()) {
      bounds_ = DeviceBuffer<BoundCol>(bounds.size());
      bounds_.copy_from_host(bounds.data(), bounds.size());
    }
    params_ = DeviceBuffer<ParamsF>(params.size());
    params_.copy_from_host(params.data(), params.size());
    rows_ = DeviceBuffer<BlockRow>(rows.size());
    rows_.copy_from_host(rows.data(), rows.size());
    begin_ = DeviceBuffer<int>(begin.size());
    begin_.copy_from_host(begin.data(), begin.size());
  }

  int num_variables() const override { return Eval::Vars::kNumX; }
  int instances() const override { return instances_; }
  bool scaled() const override { return !unit_; }

  void violation_sq(const float* x, const int* instance, int batch, float* sq, float* grad,
                    void* stream) const override {
    DGCS_CHECK(batch >= 0, "cuda ProblemBatch::violation_sq: batch must be >= 0, it is " + std::to_string(batch));
    if (batch == 0) return;
    DGCS_CHECK(x && instance && sq, "cuda ProblemBatch::violation_sq: x, instance and sq must not be null");
    const int blocks = (batch + kThreads - 1) / kThreads;
    violation_kernel<Eval><<<blocks, kThreads, 0, static_cast<cudaStream_t>(stream)>>>(
        params_.data(), rows_.data(), begin_.data(), instances_, x, instance, batch, sq, grad,
        bounds_.size() ? bounds_.data() : nullptr);
    DGCS_CUDA_CHECK(cudaGetLastError());
  }

 private:
  int instances_;
  bool unit_;
  DeviceBuffer<ParamsF> params_;
  DeviceBuffer<BlockRow> rows_;
  DeviceBuffer<int> begin_;
  DeviceBuffer<BoundCol> bounds_;
};


// Records the blocks one evaluation emits (kind, index, rows, var_mask), as LayoutSink does on
// the host; f and J go to scratch so that every row function runs as in the other sinks.
template <class T, class Vars>
struct RecordSink {
  blocks::BlockEntry* out;
  int capacity;
  int count = 0;
  T f[64];
  T J[1024];
  __device__ T* begin(int kind, int index, int rows, int var_mask, T*& Jout) {
    if (count < capacity) out[count] = {kind, index, rows, var_mask};
    ++count;
    const int n = rows * Vars::cols(var_mask);
    if (rows > 64 || n > 1024) __trap();
    for (int i = 0; i < n; ++i) J[i] = T(0);
    Jout = J;
    return f;
  }
};

template <class Eval, class T>
__global__ void layout_kernel(const typename Eval::template Params<T>* __restrict__ params, const T* __restrict__ x,
                              blocks::BlockEntry* out, int capacity, int* count) {
  count[1] = int(sizeof(*params));  // the device's layout of the parameters must be the host's
  T xl[Eval::Vars::kNumX];
  for (int i = 0; i < Eval::Vars::kNumX; ++i) xl[i] = x[i];
  RecordSink<T, typename Eval::Vars> sink;
  sink.out = out;
  sink.capacity = capacity;
  Eval::evaluate(*params, xl, sink);
  *count = sink.count;
}

template <class Eval, class T>
std::vector<blocks::BlockEntry> layout_on_device(const typename Eval::template Params<T>& params, const T* x) {
  const int capacity = 4096;
  DeviceBuffer<typename Eval::template Params<T>> d_params(1);
  d_params.copy_from_host(&params, 1);
  DeviceBuffer<T> d_x(size_t(Eval::Vars::kNumX));
  d_x.copy_from_host(x, d_x.size());
  DeviceBuffer<blocks::BlockEntry> d_out{static_cast<size_t>(capacity)};
  DeviceBuffer<int> d_count(2);
  layout_kernel<Eval, T><<<1, 1>>>(d_params.data(), d_x.data(), d_out.data(), capacity, d_count.data());
  DGCS_CUDA_CHECK(cudaGetLastError());
  DGCS_CUDA_CHECK(cudaDeviceSynchronize());
  int count_size[2] = {0, 0};
  d_count.copy_to_host(count_size, 2);
  if (count_size[1] != int(sizeof(params)))
    throw Error("device_block_layout: the parameters take " + std::to_string(count_size[1]) + " bytes on the device, " +
                std::to_string(sizeof(params)) + " on the host");
  const int count = count_size[0];
  std::vector<blocks::BlockEntry> out(size_t(std::min(count, capacity)));
  d_out.copy_to_host(out.data(), out.size());
  return out;
}

template <class Eval>
void launch_evaluate(const typename Eval::template Params<float>* params, const float* X, int batch, int m, int nnz,
                     float* F, float* J, void* stream) {
  const int blocks = (batch + kThreads - 1) / kThreads;
  evaluate_kernel<Eval><<<blocks, kThreads, 0, static_cast<cudaStream_t>(stream)>>>(params, X, batch, m, nnz, F, J);
  DGCS_CUDA_CHECK(cudaGetLastError());
}

}  // namespace

void evaluate_pick_place_device(const pick_place::Params<float>* params, const float* X, int batch, int m, int nnz,
                                float* F, float* J, void* stream) {
  DGCS_CHECK(batch >= 0 && m > 0 && nnz > 0, "evaluate_pick_place_device: bad sizes");
  if (batch == 0) return;
  DGCS_CHECK(params && X && F, "evaluate_pick_place_device: null pointer");
  launch_evaluate<pick_place::Eval>(params, X, batch, m, nnz, F, J, stream);
}


namespace {
template <class T>
std::vector<blocks::BlockEntry> device_block_layout_of(const Problem& problem, const T* x) {
  std::vector<blocks::BlockEntry> out;
  const bool known = with_task(problem, [&](const auto& p) {
    if constexpr (std::is_same_v<T, float>)
      out = layout_on_device<typename std::decay_t<decltype(p)>::Task, T>(p.params_float(), x);
    else
      out = layout_on_device<typename std::decay_t<decltype(p)>::Task, T>(p.params(), x);
  });
  if (!known) throw Error("device_block_layout: the cuda backend does not support the " + problem.task() + " problem");
  return out;
}
}  // namespace

std::vector<blocks::BlockEntry> device_block_layout(const Problem& problem, const float* x) { return device_block_layout_of(problem, x); }
std::vector<blocks::BlockEntry> device_block_layout(const Problem& problem, const double* x) { return device_block_layout_of(problem, x); }

bool CudaBackend::supports(const Problem& problem) const {
  return with_task(problem, [](const auto&) {});
}

void CudaBackend::evaluate_batch(const Problem& problem, const float* X, int batch, float* F, float* J) const {
  DGCS_CHECK(batch >= 0, "cuda evaluate_batch: batch must be >= 0");
  const bool known = with_task(problem, [&](const auto& p) {
    using P = std::decay_t<decltype(p)>;
    using ParamsF = typename P::ParamsF;
    if (batch == 0) return;
    DGCS_CHECK(X && F, "cuda evaluate_batch: X and F must not be null");
    const int n = problem.num_variables(), m = problem.num_constraints(), nnz = problem.jacobian_nnz();
    DeviceBuffer<ParamsF> d_params(1);
    d_params.copy_from_host(&p.params_float(), 1);
    DeviceBuffer<float> d_X(size_t(batch) * n), d_F(size_t(batch) * m);
    DeviceBuffer<float> d_J(J ? size_t(batch) * nnz : 0);
    d_X.copy_from_host(X, d_X.size());
    launch_evaluate<typename P::Task>(d_params.data(), d_X.data(), batch, m, nnz, d_F.data(), J ? d_J.data() : nullptr,
                                      nullptr);
    DGCS_CUDA_CHECK(cudaDeviceSynchronize());
    d_F.copy_to_host(F, d_F.size());
    if (J) d_J.copy_to_host(J, d_J.size());
  });
  if (!known) throw Error("the cuda backend does not support the " + problem.task() + " problem");
}

std::unique_ptr<ProblemBatch> CudaBackend::prepare(const std::vector<const Problem*>& problems) const {
  return prepare(problems, BatchOptions{});
}

std::unique_ptr<ProblemBatch> CudaBackend::prepare(const std::vector<const Problem*>& problems,
                                                   const BatchOptions& options) const {
  check_batch_problems(problems, "cuda");
  std::unique_ptr<ProblemBatch> out;
  const bool known = with_task(*problems[0], [&](const auto& p) {
    using P = std::decay_t<decltype(p)>;
    out = std::make_unique<CudaProblemBatch<typename P::Task>>(problems, options);
  });
  if (!known) throw Error("cuda backend: prepare: the " + problems[0]->task() + " problem is not supported (known: "
                          "pick-place, handover, assembly)");
  return out;
}

}  // namespace dgcs::cuda
