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


// The index work is per block where it can be: blockIdx.z walks the rows r of cols (channel and
// kernel offset, uniform in the block), threads the output positions p (32-bit), and each thread
// loops over a share of the samples n (blockIdx.y of kSampleBlocks), so no thread divides a
// 64-bit index and every block does enough work. ncu on the H200, B = 1024 training step: one
// thread per element of cols with six 64-bit divisions each: im2col 1.54 ms a call (59 % of the
// GPU time); 32-bit index math with one element per thread: 1.15 ms (block scheduling then
// dominated: ~500 k blocks of one store a thread); this layout: the step 1.6-2.0x faster
// (docs/nn.md, "First GPU runs").
constexpr int kPosThreads = 128;
constexpr int kSampleBlocks = 16;
dim3 pos_grid(std::int64_t positions, int rows, std::int64_t planes) {
  return dim3(unsigned((positions + kPosThreads - 1) / kPosThreads), unsigned(std::min(rows, kSampleBlocks)),
              unsigned(std::min<std::int64_t>(planes, 65535)));
}

__global__ void im2col_kernel(ConvGeom g, const float* x /* rows x c x h x w */, int rows, float* cols /* nr x rows npos */) {
  const int ho = g.ho(), wo = g.wo(), kk = g.k * g.k;
  const int npos = ho * wo, nr = g.c * kk;
  const std::int64_t K = std::int64_t(npos) * rows;
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= npos) return;
  const int i = p / wo, j = p - i * wo;
  for (int r = blockIdx.z; r < nr; r += gridDim.z) {
    const int c = r / kk, pq = r - c * kk, pk = pq / g.k, q = pq - pk * g.k;
    const int ih = i * g.stride - g.pad + pk, iw = j * g.stride - g.pad + q;
    const bool inside = ih >= 0 && ih < g.h && iw >= 0 && iw < g.w;
    for (int n = blockIdx.y; n < rows; n += gridDim.y)
      cols[r * K + std::int64_t(n) * npos + p] =
          inside ? x[((std::int64_t(n) * g.c + c) * g.h + ih) * g.w + iw] : 0.f;
  }
}

// dx[n][c][ih][iw] = sum over the kernel positions (p', q') that reach it of dcols[r][n npos + i wo + j].
// blockIdx.z: channel c, blockIdx.y: sample n, threads: the input positions.
__global__ void col2im_kernel(ConvGeom g, const float* dcols /* nr x rows npos */, int rows, float* dx /* rows x c x h x w */) {
  const int ho = g.ho(), wo = g.wo(), hw = g.h * g.w;
  const int npos = ho * wo;
  const std::int64_t K = std::int64_t(npos) * rows;
  const int t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t >= hw) return;
  const int ih = t / g.w, iw = t - ih * g.w;
  for (int c = blockIdx.z; c < g.c; c += gridDim.z)
    for (int n = blockIdx.y; n < rows; n += gridDim.y) {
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
          s += dcols[r * K + std::int64_t(n) * npos + i * wo + j];
        }
      }
      dx[(std::int64_t(n) * g.c + c) * hw + t] = s;
    }
}

// y[n][o][p] = T[o][n npos + p] + b[o] (b nullable). blockIdx.z: o, blockIdx.y: n, threads: p.
__global__ void unfold_out_kernel(const float* T, int rows, int o, int npos, const float* b, float* y) {
  const std::int64_t K = std::int64_t(npos) * rows;
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= npos) return;
  for (int oc = blockIdx.z; oc < o; oc += gridDim.z) {
    const float bias = b ? b[oc] : 0.f;
    for (int n = blockIdx.y; n < rows; n += gridDim.y) {
      const float v = T[oc * K + std::int64_t(n) * npos + p];
      y[(std::int64_t(n) * o + oc) * npos + p] = b ? v + bias : v;
    }
  }
}

// dT[o][n npos + p] = dy[n][o][p].
__global__ void fold_dy_kernel(const float* dy, int rows, int o, int npos, float* dT) {
  const std::int64_t K = std::int64_t(npos) * rows;
  const int p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= npos) return;
  for (int oc = blockIdx.z; oc < o; oc += gridDim.z)
    for (int n = blockIdx.y; n < rows; n += gridDim.y)
      dT[oc * K + std::int64_t(n) * npos + p] = dy[(std::int64_t(n) * o + oc) * npos + p];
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
  im2col_kernel<<<pos_grid(npos, rows, nr), kPosThreads, 0, s>>>(g, x, rows, cols);
  DGCS_CUDA_LAUNCH_CHECK("im2col_kernel");
  gemm_rm(be, s, false, false, g.o, int(K), int(nr), 1.f, w, int(nr), cols, int(K), 0.f, T, int(K));
  unfold_out_kernel<<<pos_grid(npos, rows, g.o), kPosThreads, 0, s>>>(T, rows, g.o, int(npos), b, y);
  DGCS_CUDA_LAUNCH_CHECK("unfold_out_kernel");
}

void conv2d_backward(CudaNnBackend::Impl& be, cudaStream_t s, const ConvGeom& g, const float* x, int rows, const float* w,
                     const float* dy, float* dx, float* dw, float* db, CudaWorkspace& ws) {
  if (rows <= 0 || (!dx && !dw && !db)) return;
  const std::int64_t npos = std::int64_t(g.ho()) * g.wo(), K = npos * rows, nr = std::int64_t(g.c) * g.k * g.k;
  check_int(K, "batch x output positions");
  float* dT = ws.get(CudaWorkspace::kConvT, std::size_t(g.o * K), s);
  fold_dy_kernel<<<pos_grid(npos, rows, g.o), kPosThreads, 0, s>>>(dy, rows, g.o, int(npos), dT);
  DGCS_CUDA_LAUNCH_CHECK("fold_dy_kernel");
  if (db) add_row_sums(be, s, dT, g.o, K, db, ws);
  if (dw) {
    float* cols = ws.get(CudaWorkspace::kCols, std::size_t(nr * K), s);
    im2col_kernel<<<pos_grid(npos, rows, nr), kPosThreads, 0, s>>>(g, x, rows, cols);
    DGCS_CUDA_LAUNCH_CHECK("im2col_kernel");
    gemm_rm(be, s, false, true, g.o, int(nr), int(K), 1.f, dT, int(K), cols, int(K), 1.f, dw, int(nr));
  }
  if (dx) {
    float* dcols = ws.get(CudaWorkspace::kDcols, std::size_t(nr * K), s);
    gemm_rm(be, s, true, false, int(nr), int(K), g.o, 1.f, w, int(nr), dT, int(K), 0.f, dcols, int(K));
    col2im_kernel<<<pos_grid(std::int64_t(g.h) * g.w, rows, g.c), kPosThreads, 0, s>>>(g, dcols, rows, dx);
    DGCS_CUDA_LAUNCH_CHECK("col2im_kernel");
  }
}

}  // namespace dgcs::cuda
