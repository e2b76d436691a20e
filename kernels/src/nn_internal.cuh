// Internal to the CUDA network backend (kernels/src/nn_*.cu): error checks, the backend's state,
// the per-net activation buffers, contexts, workspaces and the host-side launchers of the ops.
// Pointer arguments of the launchers are device memory; shapes are commented as rows x columns.
#pragma once

#include <cublas_v2.h>
#include <cuda_runtime.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dgcs/cuda/device.h"
#include "dgcs/error.h"
#include "dgcs/kernels/nn_backend.h"
#include "dgcs/nn/model.h"

namespace dgcs::cuda {

[[noreturn]] void throw_cublas_error(int status, const char* expr, const char* file, int line);

}  // namespace dgcs::cuda

// Checks a cublasStatus_t; throws dgcs::Error naming the status, the call, file and line.
#define DGCS_CUBLAS_CHECK(expr)                                                                      \
  do {                                                                                               \
    const cublasStatus_t dgcs_blas_st_ = (expr);                                                     \
    if (dgcs_blas_st_ != CUBLAS_STATUS_SUCCESS)                                                      \
      ::dgcs::cuda::throw_cublas_error(static_cast<int>(dgcs_blas_st_), #expr, __FILE__, __LINE__);  \
  } while (0)
// After a kernel launch: the launch's own error (bad configuration, too many resources).
#define DGCS_CUDA_LAUNCH_CHECK(what) DGCS_CUDA_CHECK(cudaGetLastError())

namespace dgcs::cuda {

namespace dnn = dgcs::nn;

constexpr int kThreads = 256;
inline unsigned grid_for(std::int64_t n, int threads = kThreads) {
  const std::int64_t g = (n + threads - 1) / threads;
  return unsigned(g < 1 ? 1 : (g > 0x7fffffff ? 0x7fffffff : g));
}

// True while `s` is being captured into a graph (then nothing may allocate or synchronize).
bool stream_capturing(cudaStream_t s);

struct CudaNnBackend::Impl {
  int device = 0;
  cudaStream_t stream = nullptr;  // the backend's own (non-blocking) stream: what Stream{} means
  cublasHandle_t blas = nullptr;
  DeviceBuffer<unsigned char> blas_ws;  // cuBLAS's workspace (set after every stream switch)
  cudaStream_t blas_stream = reinterpret_cast<cudaStream_t>(~std::uintptr_t(0));
  DeviceBuffer<int> row_scratch;  // draw_rows' indices when the caller passes none

  cudaStream_t resolve(dnn::Stream s) const { return s.handle ? static_cast<cudaStream_t>(s.handle) : stream; }
  cublasHandle_t blas_on(cudaStream_t s);  // the handle, bound to s
};

// A device buffer that grows (never shrinks); growing while `s` is captured throws.
struct Scratch {
  DeviceBuffer<float> buf;
  float* get(std::size_t n, cudaStream_t s, const char* what);
};

// The activations of one layer list at up to max_rows rows: act[i] is layer i's input
// (act[L] the output), grad[i] d loss / d act[i] (grad[0] only where the input gradient is wanted).
struct NetBuffers {
  const dnn::Net* net = nullptr;
  int max_rows = 0, rows = 0;  // allocated, used by the last forward
  std::vector<dnn::Shape> shapes;
  std::vector<std::int64_t> numel, param_offsets;
  std::vector<DeviceBuffer<float>> act, grad;
  NetBuffers(const dnn::Net& n, int max_rows, bool input_grad);
  const float* output() const { return act.back().data(); }
};

// b made (or remade) for net at >= rows rows unless it already is; remaking while `s` is captured
// throws, naming `what` (whose buffers).
NetBuffers& ensure_net_buffers(std::unique_ptr<NetBuffers>& b, const dnn::Net& net, int rows, bool input_grad, cudaStream_t s,
                               const char* what);

// Runs a layer list on nb.act[0] (filled by the caller), rows <= nb.max_rows.
void net_forward(CudaNnBackend::Impl& be, const dnn::Net& net, const float* params, NetBuffers& nb, int rows, struct CudaWorkspace& ws,
                 cudaStream_t s);
// Back from dout (rows x out): dparams (nullable) accumulated (+=), dinput (nullable; needs
// input_grad buffers or any pointer) overwritten; nb.grad[i] = d / d act[i] for i >= 1.
void net_backward(CudaNnBackend::Impl& be, const dnn::Net& net, const float* params, const float* dout, NetBuffers& nb, float* dparams,
                  float* dinput, CudaWorkspace& ws, cudaStream_t s);

struct CudaContext final : dnn::NetContext {
  CudaContext(const dnn::ConditionalNet& n, int batch);
  const float* output() const override { return mlp->output(); }
  const dnn::ConditionalNet* net;
  std::unique_ptr<NetBuffers> enc, mlp;  // enc: made by forward for its tau_rows; null without encoder layers
  DeviceBuffer<float> din, dfeat;        // batch x (side + features), batch x features
  const float* tau = nullptr;            // without an encoder: the features are tau itself
  int tau_rows = 0;
  bool ready = false;
  int feat_dim = 0;
};

struct CudaWorkspace final : dnn::Workspace {
  // Slots of scratch memory, each grown on first use.
  enum Slot { kCols, kDcols, kConvT, kDx, kC, kDc, kSq, kGrad, kOnes, kHat, kDout, kDin, kDfeat, kXi, kXiNext, kRowA, kRowB, kIn,
              kLnStats, kSlots };
  Scratch slot[kSlots];
  float* get(Slot s, std::size_t n, cudaStream_t st) { return slot[s].get(n, st, "CudaWorkspace"); }
  const float* ones(std::size_t n, cudaStream_t st);  // n ones (filled once, on growth)
  std::size_t ones_filled = 0;
  // The critic loss's own buffers: the encoder at batch rows, the MLP at 2 batch rows (real and
  // fake in one pass) and at batch rows (the penalty at x^), made on first use for a net and batch.
  std::unique_ptr<NetBuffers> crit_enc, crit_mlp, gp_mlp;
  NetBuffers& buffers(std::unique_ptr<NetBuffers>& b, const dnn::Net& net, int rows, bool input_grad, cudaStream_t s) {
    return ensure_net_buffers(b, net, rows, input_grad, s, "the critic loss's");
  }
};

CudaContext& cuda_context(dnn::NetContext& ctx, const dnn::ConditionalNet& net, const char* op);
CudaWorkspace& cuda_workspace(dnn::Workspace& ws, const char* op);

// ---- launchers (nn_dense.cu)
// Row-major C (M x N) = alpha op(A) op(B) + beta C, op(A) M x K, op(B) K x N; ld*: row strides.
void gemm_rm(CudaNnBackend::Impl& be, cudaStream_t s, bool ta, bool tb, int M, int N, int K, float alpha, const float* A, int lda,
             const float* B, int ldb, float beta, float* C, int ldc);
// y (rows x out) = x (rows x in) W^T + b (b nullable).
void linear_forward(CudaNnBackend::Impl& be, cudaStream_t s, const float* x, int rows, int in, int out, const float* w, const float* b,
                    float* y);
// dx (nullable) overwritten; dw, db (nullable) accumulated.
void linear_backward(CudaNnBackend::Impl& be, cudaStream_t s, const float* x, int rows, int in, int out, const float* w, const float* dy,
                     float* dx, float* dw, float* db, struct CudaWorkspace& ws);
// db (n) += sum_r a[r][j] over rows x n (cuBLAS gemv with a ones vector of the workspace).
void add_column_sums(CudaNnBackend::Impl& be, cudaStream_t s, const float* a, int rows, int n, float* db, CudaWorkspace& ws);
// db (rows) += sum_j a[r][j] over rows x n.
void add_row_sums(CudaNnBackend::Impl& be, cudaStream_t s, const float* a, int rows, std::int64_t n, float* db, CudaWorkspace& ws);
void leaky_relu_forward(cudaStream_t s, const float* x, std::int64_t n, float slope, float* y);
// dx = x > 0 ? dy : slope dy (also the frozen-mask pass: x the forward's input, dy the tangent).
void leaky_relu_backward(cudaStream_t s, const float* x, std::int64_t n, float slope, const float* dy, float* dx);
void tanh_forward(cudaStream_t s, const float* x, std::int64_t n, float* y);
void tanh_backward(cudaStream_t s, const float* y, std::int64_t n, const float* dy, float* dx);
void layer_norm_forward(cudaStream_t s, const float* x, int rows, int n, const float* gain, const float* bias, float eps, float* y);
void layer_norm_backward(cudaStream_t s, const float* x, int rows, int n, const float* gain, float eps, const float* dy, float* dx,
                         float* dgain, float* dbias, float* stats /* rows x 2 scratch */);
void head_forward(cudaStream_t s, const std::vector<dnn::HeadSegment>& segs, const float* x, int rows, int n, float* y);
void head_backward(cudaStream_t s, const std::vector<dnn::HeadSegment>& segs, const float* x, int rows, int n, const float* dy, float* dx);
// y (rows x (na + nb)) = [a, b[b_rows == 1 ? 0 : row]].
void concat_rows(cudaStream_t s, const float* a, int na, const float* b, int nb, int rows, bool b_shared, float* y);
// da (rows x na, nullable), db (rows x nb, nullable) from dy (rows x (na + nb)).
void split_rows(cudaStream_t s, const float* dy, int na, int nb, int rows, float* da, float* db);
// out[j] = sum_r (r ascending) x[r][j], rows x n.
void column_sums(cudaStream_t s, const float* x, int rows, int n, float* out, bool accumulate);
void fill(cudaStream_t s, float* x, std::int64_t n, float v);
void scale(cudaStream_t s, float* x, std::int64_t n, float a);
void axpy(cudaStream_t s, float* y, const float* x, std::int64_t n, float a);  // y += a x
void critic_input_forward(cudaStream_t s, const dnn::CriticInput& enc, int x_dim, const float* x, int rows, float* c);
void critic_input_backward(cudaStream_t s, const dnn::CriticInput& enc, int x_dim, const float* x, int rows, const float* dc, float* dx);

// ---- convolution (nn_conv.cu), NCHW, weights [o][c][k][k]
struct ConvGeom {
  int c = 0, h = 0, w = 0, o = 0, k = 0, stride = 1, pad = 0;
  __host__ __device__ int ho() const { return (h + 2 * pad - k) / stride + 1; }
  __host__ __device__ int wo() const { return (w + 2 * pad - k) / stride + 1; }
};
ConvGeom conv_geom(const dnn::Layer& l, const dnn::Shape& in);
// y (rows x o x ho x wo) = conv(x) + b (b nullable).
void conv2d_forward(CudaNnBackend::Impl& be, cudaStream_t s, const ConvGeom& g, const float* x, int rows, const float* w, const float* b,
                    float* y, CudaWorkspace& ws);
// dx (nullable) overwritten; dw, db (nullable) accumulated.
void conv2d_backward(CudaNnBackend::Impl& be, cudaStream_t s, const ConvGeom& g, const float* x, int rows, const float* w,
                     const float* dy, float* dx, float* dw, float* db, CudaWorkspace& ws);

}  // namespace dgcs::cuda
