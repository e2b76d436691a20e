// Dense ops of the CUDA network backend: the matrix products (cuBLAS SGEMM, FP32), linear layers,
// activations, layer norm, the generator's head, concatenation, the critic's input form.
// Elementwise and per-row kernels compute each element with the CPU reference's formula
// (cpu/src/nn_ops.cpp, nn_critic_input.cpp); sums run in another order (warp trees, cuBLAS), so
// results agree with the CPU to rounding, not bit for bit.
#include <cmath>

#include "nn_internal.cuh"

namespace dgcs::cuda {

// ---------------------------------------------------------------- matrix products

void gemm_rm(CudaNnBackend::Impl& be, cudaStream_t s, bool ta, bool tb, int M, int N, int K, float alpha, const float* A, int lda,
             const float* B, int ldb, float beta, float* C, int ldc) {
  if (M <= 0 || N <= 0) return;
  // Row-major C = op(A) op(B) is column-major C^T = op(B)^T op(A)^T: the same flags, operands swapped.
  DGCS_CUBLAS_CHECK(cublasSgemm(be.blas_on(s), tb ? CUBLAS_OP_T : CUBLAS_OP_N, ta ? CUBLAS_OP_T : CUBLAS_OP_N, N, M, K, &alpha, B, ldb, A,
                                lda, &beta, C, ldc));
}

namespace {
__global__ void fill_kernel(float* x, std::int64_t n, float v) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x) x[i] = v;
}
__global__ void scale_kernel(float* x, std::int64_t n, float a) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    x[i] = x[i] * a;
}
__global__ void axpy_kernel(float* y, const float* x, std::int64_t n, float a) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    y[i] = __fadd_rn(y[i], __fmul_rn(a, x[i]));  // the CPU's dx += scale * grad, unfused
}
__global__ void bias_rows_kernel(float* y /* rows x out */, const float* b /* out */, int rows, int out) {
  const std::int64_t total = std::int64_t(rows) * out;
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < total; i += std::int64_t(gridDim.x) * blockDim.x)
    y[i] = b[i % out];
}
constexpr unsigned kMaxGrid = 65535u * 8u;
unsigned eg(std::int64_t n) { return std::min<unsigned>(grid_for(n), kMaxGrid); }
}  // namespace

void fill(cudaStream_t s, float* x, std::int64_t n, float v) {
  if (n <= 0) return;
  fill_kernel<<<eg(n), kThreads, 0, s>>>(x, n, v);
  DGCS_CUDA_LAUNCH_CHECK("fill_kernel");
}
void scale(cudaStream_t s, float* x, std::int64_t n, float a) {
  if (n <= 0) return;
  scale_kernel<<<eg(n), kThreads, 0, s>>>(x, n, a);
  DGCS_CUDA_LAUNCH_CHECK("scale_kernel");
}
void axpy(cudaStream_t s, float* y, const float* x, std::int64_t n, float a) {
  if (n <= 0) return;
  axpy_kernel<<<eg(n), kThreads, 0, s>>>(y, x, n, a);
  DGCS_CUDA_LAUNCH_CHECK("axpy_kernel");
}

const float* CudaWorkspace::ones(std::size_t n, cudaStream_t st) {
  if (n > ones_filled || slot[kOnes].buf.size() < n) {
    float* p = get(kOnes, n, st);
    fill(st, p, std::int64_t(n), 1.f);
    ones_filled = n;
  }
  return slot[kOnes].buf.data();
}

void add_column_sums(CudaNnBackend::Impl& be, cudaStream_t s, const float* a, int rows, int n, float* db, CudaWorkspace& ws) {
  if (rows <= 0 || n <= 0) return;
  const float* ones = ws.ones(std::size_t(rows), s);
  const float one = 1.f;
  // a (rows x n row-major) is column-major n x rows: db = A 1.
  DGCS_CUBLAS_CHECK(cublasSgemv(be.blas_on(s), CUBLAS_OP_N, n, rows, &one, a, n, ones, 1, &one, db, 1));
}

void add_row_sums(CudaNnBackend::Impl& be, cudaStream_t s, const float* a, int rows, std::int64_t n, float* db, CudaWorkspace& ws) {
  if (rows <= 0 || n <= 0) return;
  DGCS_CHECK(n <= 0x7fffffff, "add_row_sums: rows too long for cuBLAS");
  const float* ones = ws.ones(std::size_t(n), s);
  const float one = 1.f;
  // a (rows x n row-major) is column-major n x rows: db = A^T 1.
  DGCS_CUBLAS_CHECK(cublasSgemv(be.blas_on(s), CUBLAS_OP_T, int(n), rows, &one, a, int(n), ones, 1, &one, db, 1));
}

void linear_forward(CudaNnBackend::Impl& be, cudaStream_t s, const float* x, int rows, int in, int out, const float* w, const float* b,
                    float* y) {
  if (b) {
    bias_rows_kernel<<<eg(std::int64_t(rows) * out), kThreads, 0, s>>>(y, b, rows, out);
    DGCS_CUDA_LAUNCH_CHECK("bias_rows_kernel");
  }
  gemm_rm(be, s, false, true, rows, out, in, 1.f, x, in, w, in, b ? 1.f : 0.f, y, out);
}

void linear_backward(CudaNnBackend::Impl& be, cudaStream_t s, const float* x, int rows, int in, int out, const float* w, const float* dy,
                     float* dx, float* dw, float* db, CudaWorkspace& ws) {
  if (dx) gemm_rm(be, s, false, false, rows, in, out, 1.f, dy, out, w, in, 0.f, dx, in);  // dx = dy W
  if (dw) gemm_rm(be, s, true, false, out, in, rows, 1.f, dy, out, x, in, 1.f, dw, in);   // dW += dy^T x
  if (db) add_column_sums(be, s, dy, rows, out, db, ws);
}

// ---------------------------------------------------------------- activations

namespace {
__global__ void leaky_fwd_kernel(const float* x, std::int64_t n, float slope, float* y) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x) {
    const float v = x[i];
    y[i] = v > 0.f ? v : __fmul_rn(slope, v);
  }
}
__global__ void leaky_bwd_kernel(const float* x, std::int64_t n, float slope, const float* dy, float* dx) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    dx[i] = x[i] > 0.f ? dy[i] : __fmul_rn(slope, dy[i]);
}
__global__ void tanh_fwd_kernel(const float* x, std::int64_t n, float* y) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    y[i] = tanhf(x[i]);
}
__global__ void tanh_bwd_kernel(const float* y, std::int64_t n, const float* dy, float* dx) {
  for (std::int64_t i = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; i < n; i += std::int64_t(gridDim.x) * blockDim.x)
    dx[i] = __fmul_rn(dy[i], __fsub_rn(1.f, __fmul_rn(y[i], y[i])));
}
}  // namespace

void leaky_relu_forward(cudaStream_t s, const float* x, std::int64_t n, float slope, float* y) {
  if (n <= 0) return;
  leaky_fwd_kernel<<<eg(n), kThreads, 0, s>>>(x, n, slope, y);
  DGCS_CUDA_LAUNCH_CHECK("leaky_fwd_kernel");
}
void leaky_relu_backward(cudaStream_t s, const float* x, std::int64_t n, float slope, const float* dy, float* dx) {
  if (n <= 0) return;
  leaky_bwd_kernel<<<eg(n), kThreads, 0, s>>>(x, n, slope, dy, dx);
  DGCS_CUDA_LAUNCH_CHECK("leaky_bwd_kernel");
}
void tanh_forward(cudaStream_t s, const float* x, std::int64_t n, float* y) {
  if (n <= 0) return;
  tanh_fwd_kernel<<<eg(n), kThreads, 0, s>>>(x, n, y);
  DGCS_CUDA_LAUNCH_CHECK("tanh_fwd_kernel");
}
void tanh_backward(cudaStream_t s, const float* y, std::int64_t n, const float* dy, float* dx) {
  if (n <= 0) return;
  tanh_bwd_kernel<<<eg(n), kThreads, 0, s>>>(y, n, dy, dx);
  DGCS_CUDA_LAUNCH_CHECK("tanh_bwd_kernel");
}

// ---------------------------------------------------------------- layer norm (a warp per row)

namespace {
__device__ float warp_sum(float v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}
constexpr int kWarpsPerBlock = 8;

__global__ void ln_fwd_kernel(const float* x /* rows x n */, int rows, int n, const float* gain, const float* bias, float eps,
                              float* y /* rows x n */) {
  const int row = blockIdx.x * kWarpsPerBlock + threadIdx.x / 32, lane = threadIdx.x % 32;
  if (row >= rows) return;
  const float* xr = x + std::int64_t(row) * n;
  float s = 0.f;
  for (int i = lane; i < n; i += 32) s += xr[i];
  const float mu = warp_sum(s) / float(n);
  float v = 0.f;
  for (int i = lane; i < n; i += 32) v += (xr[i] - mu) * (xr[i] - mu);
  const float var = warp_sum(v) / float(n);
  const float rstd = 1.f / sqrtf(var + eps);
  float* yr = y + std::int64_t(row) * n;
  for (int i = lane; i < n; i += 32) yr[i] = gain[i] * (xr[i] - mu) * rstd + bias[i];
}

__global__ void ln_bwd_kernel(const float* x, int rows, int n, const float* gain, float eps, const float* dy, float* dx /* nullable */,
                              float* stats /* rows x 2: mu, rstd */) {
  const int row = blockIdx.x * kWarpsPerBlock + threadIdx.x / 32, lane = threadIdx.x % 32;
  if (row >= rows) return;
  const float* xr = x + std::int64_t(row) * n;
  const float* dyr = dy + std::int64_t(row) * n;
  float s = 0.f;
  for (int i = lane; i < n; i += 32) s += xr[i];
  const float mu = warp_sum(s) / float(n);
  float v = 0.f;
  for (int i = lane; i < n; i += 32) v += (xr[i] - mu) * (xr[i] - mu);
  const float var = warp_sum(v) / float(n);
  const float rstd = 1.f / sqrtf(var + eps);
  if (lane == 0) stats[2 * row] = mu, stats[2 * row + 1] = rstd;
  if (!dx) return;
  float md = 0.f, mdx = 0.f;
  for (int i = lane; i < n; i += 32) {
    const float xh = (xr[i] - mu) * rstd, d = dyr[i] * gain[i];
    md += d;
    mdx += d * xh;
  }
  md = warp_sum(md) / float(n);
  mdx = warp_sum(mdx) / float(n);
  float* dxr = dx + std::int64_t(row) * n;
  for (int i = lane; i < n; i += 32) {
    const float xh = (xr[i] - mu) * rstd, d = dyr[i] * gain[i];
    dxr[i] = rstd * (d - md - xh * mdx);
  }
}

// dgain[i] += sum_r dy xhat, dbias[i] += sum_r dy: a thread per feature, rows ascending.
__global__ void ln_param_kernel(const float* x, int rows, int n, const float* dy, const float* stats, float* dgain, float* dbias) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  float g = 0.f, b = 0.f;
  for (int r = 0; r < rows; ++r) {
    const float d = dy[std::int64_t(r) * n + i];
    g += d * (x[std::int64_t(r) * n + i] - stats[2 * r]) * stats[2 * r + 1];
    b += d;
  }
  if (dgain) dgain[i] += g;
  if (dbias) dbias[i] += b;
}
}  // namespace

void layer_norm_forward(cudaStream_t s, const float* x, int rows, int n, const float* gain, const float* bias, float eps, float* y) {
  if (rows <= 0) return;
  ln_fwd_kernel<<<(rows + kWarpsPerBlock - 1) / kWarpsPerBlock, 32 * kWarpsPerBlock, 0, s>>>(x, rows, n, gain, bias, eps, y);
  DGCS_CUDA_LAUNCH_CHECK("ln_fwd_kernel");
}

void layer_norm_backward(cudaStream_t s, const float* x, int rows, int n, const float* gain, float eps, const float* dy, float* dx,
                         float* dgain, float* dbias, float* stats) {
  if (rows <= 0) return;
  ln_bwd_kernel<<<(rows + kWarpsPerBlock - 1) / kWarpsPerBlock, 32 * kWarpsPerBlock, 0, s>>>(x, rows, n, gain, eps, dy, dx, stats);
  DGCS_CUDA_LAUNCH_CHECK("ln_bwd_kernel");
  if (dgain || dbias) {
    ln_param_kernel<<<grid_for(n), kThreads, 0, s>>>(x, rows, n, dy, stats, dgain, dbias);
    DGCS_CUDA_LAUNCH_CHECK("ln_param_kernel");
  }
}

// ---------------------------------------------------------------- segment lists as kernel arguments

namespace {
// A head's or a critic input's segments, passed by value (no device memory: a captured launch
// keeps its arguments). a, b indexed by the x column (the segments tile x).
constexpr int kMaxSegs = 64, kMaxCols = 384;  // sizeof ~ 3.6 KB, under the classic 4 KB argument limit
struct Segs {
  int n = 0;
  short kind[kMaxSegs], offset[kMaxSegs], size[kMaxSegs], out_offset[kMaxSegs];
  float a[kMaxCols], b[kMaxCols];
};

Segs pack_head(const std::vector<dnn::HeadSegment>& segs, int n) {
  DGCS_CHECK(int(segs.size()) <= kMaxSegs && n <= kMaxCols, "CudaNnBackend: the head has " + std::to_string(segs.size()) +
                                                                 " segments over " + std::to_string(n) + " values; at most " +
                                                                 std::to_string(kMaxSegs) + " / " + std::to_string(kMaxCols) + " here");
  Segs p;
  p.n = int(segs.size());
  for (int i = 0; i < kMaxCols; ++i) p.a[i] = 0.f, p.b[i] = 0.f;
  for (int k = 0; k < p.n; ++k) {
    const dnn::HeadSegment& s = segs[std::size_t(k)];
    DGCS_CHECK(s.offset >= 0 && s.size >= 0 && s.offset + s.size <= n, "CudaNnBackend: a head segment lies outside the layer");
    p.kind[k] = short(s.kind), p.offset[k] = short(s.offset), p.size[k] = short(s.size), p.out_offset[k] = short(s.offset);
    if (s.kind != dnn::HeadKind::kUnit)
      for (int i = 0; i < s.size; ++i) p.a[s.offset + i] = s.a[std::size_t(i)], p.b[s.offset + i] = s.b[std::size_t(i)];
  }
  return p;
}

Segs pack_input(const dnn::CriticInput& enc, int x_dim) {
  DGCS_CHECK(int(enc.segments.size()) <= kMaxSegs && x_dim <= kMaxCols, "CudaNnBackend: the critic input has " +
                                                                             std::to_string(enc.segments.size()) + " segments over " +
                                                                             std::to_string(x_dim) + " values; at most " +
                                                                             std::to_string(kMaxSegs) + " / " + std::to_string(kMaxCols));
  dnn::validate_critic_input(enc, x_dim);
  Segs p;
  p.n = int(enc.segments.size());
  for (int i = 0; i < kMaxCols; ++i) p.a[i] = 0.f, p.b[i] = 0.f;
  int o = 0;
  for (int k = 0; k < p.n; ++k) {
    const dnn::InputSegment& s = enc.segments[std::size_t(k)];
    p.kind[k] = short(s.kind), p.offset[k] = short(s.offset), p.size[k] = short(s.size), p.out_offset[k] = short(o);
    if (s.kind == dnn::InputKind::kAffine)
      for (int i = 0; i < s.size; ++i) p.a[s.offset + i] = s.a[std::size_t(i)], p.b[s.offset + i] = s.b[std::size_t(i)];
    if (s.kind == dnn::InputKind::kAngle) p.a[s.offset] = s.a[0];
    o += dnn::input_kind_out_size(s.kind, s.size);
  }
  return p;
}

constexpr float kUnitEps = 1e-12f;  // model.h: x = y / sqrt(|y|^2 + 1e-12)

__global__ void head_fwd_kernel(const Segs p, const float* x /* rows x n */, int rows, int n, float* y /* rows x n */) {
  const int r = blockIdx.x * blockDim.x + threadIdx.x;
  if (r >= rows) return;
  const float* xb = x + std::int64_t(r) * n;
  float* yb = y + std::int64_t(r) * n;
  for (int k = 0; k < p.n; ++k) {
    const int o = p.offset[k], sz = p.size[k];
    switch (dnn::HeadKind(p.kind[k])) {
      case dnn::HeadKind::kAffine:
        for (int i = o; i < o + sz; ++i) yb[i] = p.a[i] + p.b[i] * xb[i];
        break;
      case dnn::HeadKind::kTanhBox:
        for (int i = o; i < o + sz; ++i) yb[i] = p.a[i] + (p.b[i] - p.a[i]) * (tanhf(xb[i]) + 1.f) * 0.5f;
        break;
      case dnn::HeadKind::kUnit: {
        float sq = kUnitEps;
        for (int i = o; i < o + sz; ++i) sq += xb[i] * xb[i];
        const float inv = 1.f / sqrtf(sq);
        for (int i = o; i < o + sz; ++i) yb[i] = xb[i] * inv;
        break;
      }
    }
  }
}

__global__ void head_bwd_kernel(const Segs p, const float* x, int rows, int n, const float* dy, float* dx) {
  const int r = blockIdx.x * blockDim.x + threadIdx.x;
  if (r >= rows) return;
  const float* xb = x + std::int64_t(r) * n;
  const float* dyb = dy + std::int64_t(r) * n;
  float* dxb = dx + std::int64_t(r) * n;
  for (int k = 0; k < p.n; ++k) {
    const int o = p.offset[k], sz = p.size[k];
    switch (dnn::HeadKind(p.kind[k])) {
      case dnn::HeadKind::kAffine:
        for (int i = o; i < o + sz; ++i) dxb[i] = p.b[i] * dyb[i];
        break;
      case dnn::HeadKind::kTanhBox:
        for (int i = o; i < o + sz; ++i) {
          const float t = tanhf(xb[i]);
          dxb[i] = dyb[i] * (p.b[i] - p.a[i]) * 0.5f * (1.f - t * t);
        }
        break;
      case dnn::HeadKind::kUnit: {
        float sq = kUnitEps, xdy = 0.f;
        for (int i = o; i < o + sz; ++i) sq += xb[i] * xb[i], xdy += xb[i] * dyb[i];
        const float inv = 1.f / sqrtf(sq);
        const float inv3 = inv * inv * inv;
        for (int i = o; i < o + sz; ++i) dxb[i] = dyb[i] * inv - xb[i] * xdy * inv3;
        break;
      }
    }
  }
}

__global__ void input_fwd_kernel(const Segs p, const float* x /* rows x n */, int rows, int n, int cd, float* c /* rows x cd */) {
  const int r = blockIdx.x * blockDim.x + threadIdx.x;
  if (r >= rows) return;
  const float* xr = x + std::int64_t(r) * n;
  float* cr = c + std::int64_t(r) * cd;
  for (int k = 0; k < p.n; ++k) {
    const float* xs = xr + p.offset[k];
    float* cs = cr + p.out_offset[k];
    switch (dnn::InputKind(p.kind[k])) {
      case dnn::InputKind::kAffine:
        for (int i = 0; i < p.size[k]; ++i) cs[i] = (xs[i] - p.a[p.offset[k] + i]) / p.b[p.offset[k] + i];
        break;
      case dnn::InputKind::kRotation: {
        const float w = xs[0], qx = xs[1], qy = xs[2], qz = xs[3];
        cs[0] = 1.f - 2.f * (qy * qy + qz * qz);
        cs[1] = 2.f * (qx * qy + w * qz);
        cs[2] = 2.f * (qx * qz - w * qy);
        cs[3] = 2.f * (qx * qy - w * qz);
        cs[4] = 1.f - 2.f * (qx * qx + qz * qz);
        cs[5] = 2.f * (qy * qz + w * qx);
        break;
      }
      case dnn::InputKind::kAngle: {
        const float d = xs[0] - p.a[p.offset[k]];
        cs[0] = cosf(d);
        cs[1] = sinf(d);
        break;
      }
    }
  }
}

__global__ void input_bwd_kernel(const Segs p, const float* x, int rows, int n, int cd, const float* dc /* rows x cd */,
                                 float* dx /* rows x n */) {
  const int r = blockIdx.x * blockDim.x + threadIdx.x;
  if (r >= rows) return;
  const float* xr = x + std::int64_t(r) * n;
  const float* g = dc + std::int64_t(r) * cd;
  float* d = dx + std::int64_t(r) * n;
  for (int k = 0; k < p.n; ++k) {
    const float* xs = xr + p.offset[k];
    float* ds = d + p.offset[k];
    const float* gs = g + p.out_offset[k];
    switch (dnn::InputKind(p.kind[k])) {
      case dnn::InputKind::kAffine:
        for (int i = 0; i < p.size[k]; ++i) ds[i] = gs[i] / p.b[p.offset[k] + i];
        break;
      case dnn::InputKind::kRotation: {
        const float w = xs[0], qx = xs[1], qy = xs[2], qz = xs[3];
        ds[0] = 2.f * (gs[1] * qz - gs[2] * qy - gs[3] * qz + gs[5] * qx);
        ds[1] = 2.f * (gs[1] * qy + gs[2] * qz + gs[3] * qy - 2.f * gs[4] * qx + gs[5] * w);
        ds[2] = 2.f * (-2.f * gs[0] * qy + gs[1] * qx - gs[2] * w + gs[3] * qx + gs[5] * qz);
        ds[3] = 2.f * (-2.f * gs[0] * qz + gs[1] * w + gs[2] * qx - gs[3] * w - 2.f * gs[4] * qz + gs[5] * qy);
        break;
      }
      case dnn::InputKind::kAngle: {
        const float t = xs[0] - p.a[p.offset[k]];
        ds[0] = -sinf(t) * gs[0] + cosf(t) * gs[1];
        break;
      }
    }
  }
}

__global__ void concat_kernel(const float* a /* rows x na */, int na, const float* b /* rows (or 1) x nb */, int nb, int rows,
                              bool shared, float* y /* rows x (na + nb) */) {
  const int w = na + nb;
  const std::int64_t total = std::int64_t(rows) * w;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t r = t / w;
    const int j = int(t - r * w);
    y[t] = j < na ? a[r * na + j] : b[(shared ? 0 : r) * nb + (j - na)];
  }
}

__global__ void split_kernel(const float* dy, int na, int nb, int rows, float* da, float* db) {
  const int w = na + nb;
  const std::int64_t total = std::int64_t(rows) * w;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t r = t / w;
    const int j = int(t - r * w);
    if (j < na) {
      if (da) da[r * na + j] = dy[t];
    } else if (db) {
      db[r * nb + (j - na)] = dy[t];
    }
  }
}

// out[j] (+)= sum_r x[r][j], rows ascending from row 0 (the CPU's order).
__global__ void column_sums_kernel(const float* x, int rows, int n, float* out, bool accumulate) {
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= n) return;
  float s = x[j];
  for (int r = 1; r < rows; ++r) s += x[std::int64_t(r) * n + j];
  out[j] = accumulate ? out[j] + s : s;
}
}  // namespace

void head_forward(cudaStream_t s, const std::vector<dnn::HeadSegment>& segs, const float* x, int rows, int n, float* y) {
  const Segs p = pack_head(segs, n);
  head_fwd_kernel<<<grid_for(rows, 128), 128, 0, s>>>(p, x, rows, n, y);
  DGCS_CUDA_LAUNCH_CHECK("head_fwd_kernel");
}
void head_backward(cudaStream_t s, const std::vector<dnn::HeadSegment>& segs, const float* x, int rows, int n, const float* dy, float* dx) {
  const Segs p = pack_head(segs, n);
  head_bwd_kernel<<<grid_for(rows, 128), 128, 0, s>>>(p, x, rows, n, dy, dx);
  DGCS_CUDA_LAUNCH_CHECK("head_bwd_kernel");
}

void critic_input_forward(cudaStream_t s, const dnn::CriticInput& enc, int x_dim, const float* x, int rows, float* c) {
  if (rows <= 0) return;
  if (enc.identity()) {
    DGCS_CUDA_CHECK(cudaMemcpyAsync(c, x, sizeof(float) * std::size_t(rows) * std::size_t(x_dim), cudaMemcpyDeviceToDevice, s));
    return;
  }
  const Segs p = pack_input(enc, x_dim);
  input_fwd_kernel<<<grid_for(rows, 128), 128, 0, s>>>(p, x, rows, x_dim, dnn::critic_input_dim(enc, x_dim), c);
  DGCS_CUDA_LAUNCH_CHECK("input_fwd_kernel");
}
void critic_input_backward(cudaStream_t s, const dnn::CriticInput& enc, int x_dim, const float* x, int rows, const float* dc, float* dx) {
  if (rows <= 0) return;
  if (enc.identity()) {
    DGCS_CUDA_CHECK(cudaMemcpyAsync(dx, dc, sizeof(float) * std::size_t(rows) * std::size_t(x_dim), cudaMemcpyDeviceToDevice, s));
    return;
  }
  const Segs p = pack_input(enc, x_dim);
  input_bwd_kernel<<<grid_for(rows, 128), 128, 0, s>>>(p, x, rows, x_dim, dnn::critic_input_dim(enc, x_dim), dc, dx);
  DGCS_CUDA_LAUNCH_CHECK("input_bwd_kernel");
}

void concat_rows(cudaStream_t s, const float* a, int na, const float* b, int nb, int rows, bool b_shared, float* y) {
  const std::int64_t total = std::int64_t(rows) * (na + nb);
  if (total <= 0) return;
  concat_kernel<<<eg(total), kThreads, 0, s>>>(a, na, b, nb, rows, b_shared, y);
  DGCS_CUDA_LAUNCH_CHECK("concat_kernel");
}
void split_rows(cudaStream_t s, const float* dy, int na, int nb, int rows, float* da, float* db) {
  const std::int64_t total = std::int64_t(rows) * (na + nb);
  if (total <= 0 || (!da && !db)) return;
  split_kernel<<<eg(total), kThreads, 0, s>>>(dy, na, nb, rows, da, db);
  DGCS_CUDA_LAUNCH_CHECK("split_kernel");
}
void column_sums(cudaStream_t s, const float* x, int rows, int n, float* out, bool accumulate) {
  if (rows <= 0 || n <= 0) return;
  column_sums_kernel<<<grid_for(n), kThreads, 0, s>>>(x, rows, n, out, accumulate);
  DGCS_CUDA_LAUNCH_CHECK("column_sums_kernel");
}

void CudaNnBackend::encode_rows(const dnn::CriticInput& enc, int x_dim, const float* x, int batch, float* c, Stream st) {
  critic_input_forward(impl_->resolve(st), enc, x_dim, x, batch, c);
}
void CudaNnBackend::encode_rows_backward(const dnn::CriticInput& enc, int x_dim, const float* x, int batch, const float* dc, float* dx,
                                         Stream st) {
  critic_input_backward(impl_->resolve(st), enc, x_dim, x, batch, dc, dx);
}

}  // namespace dgcs::cuda
