// 2-D convolution of the CUDA network backend (NCHW, weights [o][c][k][k], torch's Conv2d),
// as im2col + one FP32 SGEMM over the whole batch (cuBLAS), the CPU reference's structure:
//   cols[r][n npos + p] = x[n][c][i s - pad + p'][j s - pad + q'],  r = (c k + p') k + q', p = i wo + j
//   T = W cols  (o x rows npos),  y[n][o][p] = T[o][n npos + p] + b[o]
//   backward: dT[o][n npos + p] = dy[n][o][p];  db += dT 1;  dW += dT cols^T;  dcols = W^T dT;  dx = col2im(dcols)
// Why not cuDNN: the frozen-mask penalty pass needs the weight gradient at an arbitrary "input"
// (the tangent xi), which this gives for free; the result is deterministic with no algorithm
// choice, and no TF32 can slip in (cuDNN's FP32 convolutions may use TF32 unless told not to).
// col2im gathers (each input element sums its own kernel positions): no atomics.
#include "nn_internal.cuh"

namespace dgcs::cuda {
namespace {

constexpr unsigned kMaxGrid = 65535u * 8u;
unsigned eg(std::int64_t n) { return std::min<unsigned>(grid_for(n), kMaxGrid); }

__global__ void im2col_kernel(ConvGeom g, const float* x /* rows x c x h x w */, int rows, float* cols /* nr x rows npos */) {
  const int ho = g.ho(), wo = g.wo();
  const std::int64_t npos = std::int64_t(ho) * wo, K = npos * rows, nr = std::int64_t(g.c) * g.k * g.k;
  const std::int64_t total = nr * K;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t r = t / K, rem = t - r * K;
    const std::int64_t n = rem / npos, p = rem - n * npos;
    const int c = int(r / (g.k * g.k)), pq = int(r - std::int64_t(c) * g.k * g.k), pk = pq / g.k, q = pq - pk * g.k;
    const int i = int(p / wo), j = int(p - std::int64_t(i) * wo);
    const int ih = i * g.stride - g.pad + pk, iw = j * g.stride - g.pad + q;
    cols[t] = (ih >= 0 && ih < g.h && iw >= 0 && iw < g.w) ? x[((n * g.c + c) * g.h + ih) * g.w + iw] : 0.f;
  }
}

// dx[n][c][ih][iw] = sum over the kernel positions (p', q') that reach it of dcols[r][n npos + i wo + j].
__global__ void col2im_kernel(ConvGeom g, const float* dcols /* nr x rows npos */, int rows, float* dx /* rows x c x h x w */) {
  const int ho = g.ho(), wo = g.wo();
  const std::int64_t npos = std::int64_t(ho) * wo, K = npos * rows;
  const std::int64_t total = std::int64_t(rows) * g.c * g.h * g.w;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const int iw = int(t % g.w);
    const int ih = int((t / g.w) % g.h);
    const int c = int((t / (std::int64_t(g.w) * g.h)) % g.c);
    const std::int64_t n = t / (std::int64_t(g.w) * g.h * g.c);
    float s = 0.f;
    for (int pk = 0; pk < g.k; ++pk) {
      const int in_ = ih + g.pad - pk;
      if (in_ < 0 || in_ % g.stride) continue;
      const int i = in_ / g.stride;
      if (i >= ho) continue;
      for (int q = 0; q < g.k; ++q) {
        const int jn = iw + g.pad - q;
        if (jn < 0 || jn % g.stride) continue;
        const int j = jn / g.stride;
        if (j >= wo) continue;
        const std::int64_t r = (std::int64_t(c) * g.k + pk) * g.k + q;
        s += dcols[r * K + n * npos + std::int64_t(i) * wo + j];
      }
    }
    dx[t] = s;
  }
}

// y[n][o][p] = T[o][n npos + p] + b[o] (b nullable).
__global__ void unfold_out_kernel(const float* T, int rows, int o, std::int64_t npos, const float* b, float* y) {
  const std::int64_t total = std::int64_t(rows) * o * npos, K = npos * rows;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t p = t % npos, oc = (t / npos) % o, n = t / (npos * o);
    const float v = T[oc * K + n * npos + p];
    y[t] = b ? v + b[oc] : v;
  }
}

// dT[o][n npos + p] = dy[n][o][p].
__global__ void fold_dy_kernel(const float* dy, int rows, int o, std::int64_t npos, float* dT) {
  const std::int64_t total = std::int64_t(rows) * o * npos, K = npos * rows;
  for (std::int64_t t = blockIdx.x * std::int64_t(blockDim.x) + threadIdx.x; t < total; t += std::int64_t(gridDim.x) * blockDim.x) {
    const std::int64_t p = t % npos, oc = (t / npos) % o, n = t / (npos * o);
    dT[oc * K + n * npos + p] = dy[t];
  }
}

void check_int(std::int64_t v, const char* what) {
  DGCS_CHECK(v <= 0x7fffffffll, std::string("conv2d: ") + what + " exceeds cuBLAS's int range; use a smaller batch");
}

}  // namespace

ConvGeom conv_geom(const dnn::Layer& l, const dnn::Shape& in) {
  ConvGeom g;
  g.c = int(in[0]), g.h = int(in[1]), g.w = int(in[2]);
  g.o = l.out, g.k = l.kernel, g.stride = l.stride, g.pad = l.padding;
  return g;
}

void conv2d_forward(CudaNnBackend::Impl& be, cudaStream_t s, const ConvGeom& g, const float* x, int rows, const float* w, const float* b,
                    float* y, CudaWorkspace& ws) {
  if (rows <= 0) return;
  const std::int64_t npos = std::int64_t(g.ho()) * g.wo(), K = npos * rows, nr = std::int64_t(g.c) * g.k * g.k;
  check_int(K, "batch x output positions");
  float* cols = ws.get(CudaWorkspace::kCols, std::size_t(nr * K), s);
  float* T = ws.get(CudaWorkspace::kConvT, std::size_t(g.o * K), s);
  im2col_kernel<<<eg(nr * K), kThreads, 0, s>>>(g, x, rows, cols);
  DGCS_CUDA_LAUNCH_CHECK("im2col_kernel");
  gemm_rm(be, s, false, false, g.o, int(K), int(nr), 1.f, w, int(nr), cols, int(K), 0.f, T, int(K));
  unfold_out_kernel<<<eg(g.o * K), kThreads, 0, s>>>(T, rows, g.o, npos, b, y);
  DGCS_CUDA_LAUNCH_CHECK("unfold_out_kernel");
}

void conv2d_backward(CudaNnBackend::Impl& be, cudaStream_t s, const ConvGeom& g, const float* x, int rows, const float* w,
                     const float* dy, float* dx, float* dw, float* db, CudaWorkspace& ws) {
  if (rows <= 0 || (!dx && !dw && !db)) return;
  const std::int64_t npos = std::int64_t(g.ho()) * g.wo(), K = npos * rows, nr = std::int64_t(g.c) * g.k * g.k;
  check_int(K, "batch x output positions");
  float* dT = ws.get(CudaWorkspace::kConvT, std::size_t(g.o * K), s);
  fold_dy_kernel<<<eg(g.o * K), kThreads, 0, s>>>(dy, rows, g.o, npos, dT);
  DGCS_CUDA_LAUNCH_CHECK("fold_dy_kernel");
  if (db) add_row_sums(be, s, dT, g.o, K, db, ws);
  if (dw) {
    float* cols = ws.get(CudaWorkspace::kCols, std::size_t(nr * K), s);
    im2col_kernel<<<eg(nr * K), kThreads, 0, s>>>(g, x, rows, cols);
    DGCS_CUDA_LAUNCH_CHECK("im2col_kernel");
    gemm_rm(be, s, false, true, g.o, int(nr), int(K), 1.f, dT, int(K), cols, int(K), 1.f, dw, int(nr));
  }
  if (dx) {
    float* dcols = ws.get(CudaWorkspace::kDcols, std::size_t(nr * K), s);
    gemm_rm(be, s, true, false, int(nr), int(K), g.o, 1.f, w, int(nr), dT, int(K), 0.f, dcols, int(K));
    col2im_kernel<<<eg(std::int64_t(rows) * g.c * g.h * g.w), kThreads, 0, s>>>(g, dcols, rows, dx);
    DGCS_CUDA_LAUNCH_CHECK("col2im_kernel");
  }
}

}  // namespace dgcs::cuda
