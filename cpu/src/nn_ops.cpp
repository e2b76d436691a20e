#include "dgcs/cpu/nn_ops.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "dgcs/cpu/nn_parallel.h"
#include "dgcs/error.h"
#include "nn_gemm.h"

namespace dgcs::cpu::nn {

using dgcs::nn::HeadKind;

namespace {

// Reusable per-thread scratch (no allocation, no zeroing per call: every user writes what it reads).
template <class T>
T* scratch(int slot, std::size_t n) {
  thread_local std::vector<T> buf[3];
  std::vector<T>& v = buf[slot];
  if (v.size() < n) v.resize(n);
  return v.data();
}

// Grain of the parallel loops: enough work per chunk to pay for a hand-off (~10 us).
constexpr std::int64_t kElementGrain = 1 << 15;

std::int64_t rows_grain(std::int64_t work_per_row) { return std::max<std::int64_t>(1, (1 << 16) / std::max<std::int64_t>(1, work_per_row)); }

}  // namespace

template <class T>
void linear_forward(const T* x, int batch, int in, int out, const T* w, const T* b, T* y) {
  // Rows are independent: threads over the batch, each row as the serial loop computes it.
  parallel_for(batch, rows_grain(std::int64_t(in) * out), [&](std::int64_t n0, std::int64_t n1) {
    if constexpr (std::is_same_v<T, float>) {  // the same sums through the tiled kernel (nn_gemm.h)
      for (std::int64_t n = n0; n < n1; ++n)
        for (int o = 0; o < out; ++o) y[std::size_t(n) * out + std::size_t(o)] = b ? b[o] : 0.f;
      detail::dot_rows4(int(n1 - n0), out, std::size_t(in), x + std::size_t(n0) * in, std::size_t(in), w, std::size_t(in),
                        y + std::size_t(n0) * out, std::size_t(out));
      return;
    }
    for (std::int64_t n = n0; n < n1; ++n) {
      const T* xn = x + std::size_t(n) * in;
      T* yn = y + std::size_t(n) * out;
      for (int o = 0; o < out; ++o) {
        const T* wo = w + std::size_t(o) * in;
        // Four partial sums: independent chains the CPU can overlap (the order is fixed: deterministic).
        T s0 = 0, s1 = 0, s2 = 0, s3 = 0;
        int i = 0;
        for (; i + 4 <= in; i += 4) {
          s0 += wo[i] * xn[i];
          s1 += wo[i + 1] * xn[i + 1];
          s2 += wo[i + 2] * xn[i + 2];
          s3 += wo[i + 3] * xn[i + 3];
        }
        for (; i < in; ++i) s0 += wo[i] * xn[i];
        yn[o] = (b ? b[o] : T(0)) + ((s0 + s1) + (s2 + s3));
      }
    }
  });
}

template <class T>
void linear_backward(const T* x, int batch, int in, int out, const T* w, const T* dy, T* dx, T* dw, T* db) {
  const std::int64_t work = std::int64_t(in) * out;
  // dx: rows independent (threads over the batch); dx[n][i] = sum_o (o ascending) dy[n][o] w[o][i].
  if (dx)
    parallel_for(batch, rows_grain(work), [&](std::int64_t n0, std::int64_t n1) {
      if constexpr (std::is_same_v<T, float>) {  // the same chains (o ascending, from 0) through the tiled kernel
        std::fill(dx + std::size_t(n0) * in, dx + std::size_t(n1) * in, 0.f);
        detail::gemm_acc(int(n1 - n0), in, out, dy + std::size_t(n0) * out, out, 1, w, std::size_t(in), dx + std::size_t(n0) * in,
                         std::size_t(in));
        return;
      }
      for (std::int64_t n = n0; n < n1; ++n) {
        const T* dyn = dy + std::size_t(n) * out;
        T* dxn = dx + std::size_t(n) * in;
        std::fill(dxn, dxn + in, T(0));
        for (int o = 0; o < out; ++o) {
          const T g = dyn[o];
          if (g == T(0)) continue;
          const T* wo = w + std::size_t(o) * in;
          for (int i = 0; i < in; ++i) dxn[i] += g * wo[i];
        }
      }
    });
  // dw, db: threads over the output rows o, the batch in order inside (the serial sums' order).
  if (dw || db)
    parallel_for(out, std::max<std::int64_t>(1, (1 << 16) / std::max<std::int64_t>(1, std::int64_t(in) * batch)),
                 [&](std::int64_t o0, std::int64_t o1) {
                   if constexpr (std::is_same_v<T, float>) {  // db: n ascending; dw: the same chains, tiled
                     if (db)
                       for (std::int64_t o = o0; o < o1; ++o)
                         for (int n = 0; n < batch; ++n) db[o] += dy[std::size_t(n) * out + std::size_t(o)];
                     if (dw)
                       detail::gemm_acc(int(o1 - o0), in, batch, dy + o0, 1, out, x, std::size_t(in), dw + std::size_t(o0) * in,
                                        std::size_t(in));
                     return;
                   }
                   for (std::int64_t o = o0; o < o1; ++o) {
                     T* dwo = dw ? dw + std::size_t(o) * in : nullptr;
                     for (int n = 0; n < batch; ++n) {
                       const T g = dy[std::size_t(n) * out + std::size_t(o)];
                       if (db) db[o] += g;
                       if (g == T(0) || !dwo) continue;
                       const T* xn = x + std::size_t(n) * in;
                       for (int i = 0; i < in; ++i) dwo[i] += g * xn[i];
                     }
                   }
                 });
}

namespace {

// The output columns j whose input column j s - pad + q lies inside [0, w): [lo, hi).
inline void valid_range(int q, int stride, int pad, int w, int wo, int& lo, int& hi) {
  // j s - pad + q >= 0  <=>  j >= (pad - q) / s (rounded up); j s - pad + q < w  <=>  j < (w + pad - q) / s (rounded up)
  const int a = pad - q;
  lo = a <= 0 ? 0 : (a + stride - 1) / stride;
  const int b = w + pad - q;
  hi = b <= 0 ? 0 : std::min(wo, (b + stride - 1) / stride);
  if (hi < lo) hi = lo;
}

// im2col of one sample: cols[(c k + p) k + q][i wo + j] = x[c][i s - pad + p][j s - pad + q] (0 in
// the padding). The convolution is then the matrix product y[o] = w[o] . cols, every inner loop
// running along the wo * ho output positions.
template <class T>
void im2col(const Conv2dGeom& g, const T* x, T* cols) {
  const int ho = g.ho(), wo = g.wo();
  for (int c = 0; c < g.c; ++c)
    for (int p = 0; p < g.k; ++p)
      for (int q = 0; q < g.k; ++q) {
        T* col = cols + std::size_t((c * g.k + p) * g.k + q) * ho * wo;
        int jlo, jhi;
        valid_range(q, g.stride, g.pad, g.w, wo, jlo, jhi);
        for (int i = 0; i < ho; ++i) {
          T* row = col + std::size_t(i) * wo;
          const int ih = i * g.stride - g.pad + p;
          if (ih < 0 || ih >= g.h) {
            std::fill(row, row + wo, T(0));
            continue;
          }
          const std::ptrdiff_t base = (std::ptrdiff_t(c) * g.h + ih) * g.w - g.pad + q;  // + j stride >= 0 for j >= jlo
          for (int j = 0; j < jlo; ++j) row[j] = T(0);
          const T* xs = x + (base + std::ptrdiff_t(jlo) * g.stride);  // x[base + j stride] for j = jlo
          T* rs = row + jlo;
          const int nj = jhi - jlo;
          if (g.stride == 2)  // the model's encoders: a constant stride the compiler vectorizes
            for (int j = 0; j < nj; ++j) rs[j] = xs[2 * j];
          else if (g.stride == 1)
            std::copy(xs, xs + nj, rs);
          else
            for (int j = 0; j < nj; ++j) rs[j] = xs[std::ptrdiff_t(j) * g.stride];
          for (int j = jhi; j < wo; ++j) row[j] = T(0);
        }
      }
}

// The adjoint of im2col: dx[c][i s - pad + p][j s - pad + q] += dcols[(c k + p) k + q][i wo + j].
template <class T>
void col2im_add(const Conv2dGeom& g, const T* dcols, T* dx) {
  const int ho = g.ho(), wo = g.wo();
  for (int c = 0; c < g.c; ++c)
    for (int p = 0; p < g.k; ++p)
      for (int q = 0; q < g.k; ++q) {
        const T* col = dcols + std::size_t((c * g.k + p) * g.k + q) * ho * wo;
        int jlo, jhi;
        valid_range(q, g.stride, g.pad, g.w, wo, jlo, jhi);
        for (int i = 0; i < ho; ++i) {
          const int ih = i * g.stride - g.pad + p;
          if (ih < 0 || ih >= g.h) continue;
          const T* row = col + std::size_t(i) * wo;
          const std::ptrdiff_t base = (std::ptrdiff_t(c) * g.h + ih) * g.w - g.pad + q;
          for (int j = jlo; j < jhi; ++j) dx[base + std::ptrdiff_t(j) * g.stride] += row[j];
        }
      }
}

}  // namespace

namespace {

// The three matrix products of a convolution. Each output element is summed in exactly the
// order of the plain loops they replace (documented per kernel), so the blocking below changes
// the speed only, not a bit. Blocking: four output rows updated from one load of the shared
// operand (axpy form, the inner loop along the output positions: it vectorizes), the positions
// cut into chunks whose four rows stay in the L1 cache.
constexpr std::size_t kPosChunk = 512;

// y[o][k] = b[o] + sum_r (r ascending) w[o][r] cols[r][k], o in [0, no), k in [0, npos).
template <class T>
void gemm_conv_forward(const T* w, const T* b, const T* cols, int no, std::size_t nr, std::size_t npos, T* y) {
  int o = 0;
  for (; o + 4 <= no; o += 4) {
    T* __restrict y0 = y + std::size_t(o) * npos;
    T* __restrict y1 = y0 + npos;
    T* __restrict y2 = y1 + npos;
    T* __restrict y3 = y2 + npos;
    const T* w0 = w + std::size_t(o) * nr;
    std::fill(y0, y0 + npos, b ? b[o] : T(0));
    std::fill(y1, y1 + npos, b ? b[o + 1] : T(0));
    std::fill(y2, y2 + npos, b ? b[o + 2] : T(0));
    std::fill(y3, y3 + npos, b ? b[o + 3] : T(0));
    for (std::size_t k0 = 0; k0 < npos; k0 += kPosChunk) {
      const std::size_t k1 = std::min(npos, k0 + kPosChunk);
      for (std::size_t r = 0; r < nr; ++r) {
        const T a0 = w0[r], a1 = w0[nr + r], a2 = w0[2 * nr + r], a3 = w0[3 * nr + r];
        const T* __restrict c = cols + r * npos;
        for (std::size_t k = k0; k < k1; ++k) {
          const T cv = c[k];
          y0[k] += a0 * cv;
          y1[k] += a1 * cv;
          y2[k] += a2 * cv;
          y3[k] += a3 * cv;
        }
      }
    }
  }
  for (; o < no; ++o) {
    T* yo = y + std::size_t(o) * npos;
    std::fill(yo, yo + npos, b ? b[o] : T(0));
    const T* wo = w + std::size_t(o) * nr;
    for (std::size_t r = 0; r < nr; ++r) {
      const T wv = wo[r];
      const T* col = cols + r * npos;
      for (std::size_t k = 0; k < npos; ++k) yo[k] += wv * col[k];
    }
  }
}

// dcols[r][k] = sum_o (o ascending, from 0) w[o][r] dy[o][k].
template <class T>
void gemm_conv_dcols(const T* w, const T* dy, int no, std::size_t nr, std::size_t npos, T* dcols) {
  std::fill(dcols, dcols + nr * npos, T(0));
  std::size_t r = 0;
  for (; r + 4 <= nr; r += 4) {
    T* __restrict d0 = dcols + r * npos;
    T* __restrict d1 = d0 + npos;
    T* __restrict d2 = d1 + npos;
    T* __restrict d3 = d2 + npos;
    for (std::size_t k0 = 0; k0 < npos; k0 += kPosChunk) {
      const std::size_t k1 = std::min(npos, k0 + kPosChunk);
      for (int o = 0; o < no; ++o) {
        const T* wo = w + std::size_t(o) * nr + r;
        const T a0 = wo[0], a1 = wo[1], a2 = wo[2], a3 = wo[3];
        const T* __restrict g = dy + std::size_t(o) * npos;
        for (std::size_t k = k0; k < k1; ++k) {
          const T gv = g[k];
          d0[k] += a0 * gv;
          d1[k] += a1 * gv;
          d2[k] += a2 * gv;
          d3[k] += a3 * gv;
        }
      }
    }
  }
  for (; r < nr; ++r) {
    T* dr = dcols + r * npos;
    for (int o = 0; o < no; ++o) {
      const T wv = w[std::size_t(o) * nr + r];
      const T* g = dy + std::size_t(o) * npos;
      for (std::size_t k = 0; k < npos; ++k) dr[k] += wv * g[k];
    }
  }
}

// dw[o][r] += dot(dy[o], cols[r]) for o in [o0, o1), each dot as four interleaved partial sums
// s_j = sum_{k = j mod 4} (k ascending; the tail k >= 4 floor(npos / 4) into s_0), then
// (s_0 + s_1) + (s_2 + s_3).
template <class T>
void gemm_conv_dw(const T* dy, const T* cols, int o0, int o1, std::size_t nr, std::size_t npos, T* dw) {
  for (int o = o0; o < o1; ++o) {
    const T* d = dy + std::size_t(o) * npos;
    for (std::size_t r = 0; r < nr; ++r) {
      const T* c = cols + r * npos;
      T s0 = 0, s1 = 0, s2 = 0, s3 = 0;
      std::size_t k = 0;
      for (; k + 4 <= npos; k += 4) {
        s0 += d[k] * c[k];
        s1 += d[k + 1] * c[k + 1];
        s2 += d[k + 2] * c[k + 2];
        s3 += d[k + 3] * c[k + 3];
      }
      for (; k < npos; ++k) s0 += d[k] * c[k];
      dw[std::size_t(o) * nr + r] += (s0 + s1) + (s2 + s3);
    }
  }
}

// The float products through the register-tiled kernels of nn_gemm.h: the same sums in the same
// order as the loops above (bit-identical; tests/test_nn_threads.cpp), 2-4x faster. The double
// instances (the gradient checks) keep the loops.
void gemm_conv_forward(const float* w, const float* b, const float* cols, int no, std::size_t nr, std::size_t npos, float* y) {
  for (int o = 0; o < no; ++o) std::fill(y + std::size_t(o) * npos, y + std::size_t(o + 1) * npos, b ? b[o] : 0.f);
  detail::gemm_acc(no, int(npos), int(nr), w, std::ptrdiff_t(nr), 1, cols, npos, y, npos);
}

void gemm_conv_dcols(const float* w, const float* dy, int no, std::size_t nr, std::size_t npos, float* dcols) {
  std::fill(dcols, dcols + nr * npos, 0.f);
  detail::gemm_acc(int(nr), int(npos), no, w, 1, std::ptrdiff_t(nr), dy, npos, dcols, npos);
}

void gemm_conv_dw(const float* dy, const float* cols, int o0, int o1, std::size_t nr, std::size_t npos, float* dw) {
  detail::dot_rows4(o1 - o0, int(nr), npos, dy + std::size_t(o0) * npos, npos, cols, npos, dw + std::size_t(o0) * nr, nr);
}

}  // namespace

template <class T>
void conv2d_forward(const Conv2dGeom& g, const T* x, int batch, const T* w, const T* b, T* y) {
  const std::size_t npos = std::size_t(g.ho()) * g.wo(), nr = std::size_t(g.c) * g.k * g.k;
  // Samples are independent: threads over the batch, each with its own im2col buffer.
  parallel_for(batch, 1, [&](std::int64_t n0, std::int64_t n1) {
    T* cols = scratch<T>(0, nr * npos);
    for (std::int64_t n = n0; n < n1; ++n) {
      im2col(g, x + std::size_t(n) * g.c * g.h * g.w, cols);
      gemm_conv_forward(w, b, cols, g.o, nr, npos, y + std::size_t(n) * g.o * npos);
    }
  });
}

template <class T>
void conv2d_backward(const Conv2dGeom& g, const T* x, int batch, const T* w, const T* dy, T* dx, T* dw, T* db) {
  const std::size_t npos = std::size_t(g.ho()) * g.wo(), nr = std::size_t(g.c) * g.k * g.k;
  const std::size_t in_n = std::size_t(g.c) * g.h * g.w;
  // dx: per sample (threads over the batch): dcols = w^T dy, then its col2im.
  if (dx)
    parallel_for(batch, 1, [&](std::int64_t n0, std::int64_t n1) {
      T* dcols = scratch<T>(1, nr * npos);
      for (std::int64_t n = n0; n < n1; ++n) {
        gemm_conv_dcols(w, dy + std::size_t(n) * g.o * npos, g.o, nr, npos, dcols);
        T* dxn = dx + std::size_t(n) * in_n;
        std::fill(dxn, dxn + in_n, T(0));
        col2im_add(g, dcols, dxn);
      }
    });
  if (!dw && !db) return;
  // dw, db: sums over the batch. Groups of samples in order: their im2cols (threads over the
  // samples), then threads over the output channels, the group's samples in order inside: every
  // dw[o][r] and db[o] receives its per-sample terms in the serial order (n ascending).
  constexpr int kGroup = 16;
  T* cols = dw ? scratch<T>(2, std::size_t(std::min(batch, kGroup)) * nr * npos) : nullptr;
  for (int n0 = 0; n0 < batch; n0 += kGroup) {
    const int gn = std::min(kGroup, batch - n0);
    if (dw)
      parallel_for(gn, 1, [&](std::int64_t a, std::int64_t e) {
        for (std::int64_t i = a; i < e; ++i) im2col(g, x + std::size_t(n0 + i) * in_n, cols + std::size_t(i) * nr * npos);
      });
    const std::int64_t blocks = (g.o + 1) / 2;  // chunks of whole 2-channel blocks
    parallel_for(blocks, 1, [&](std::int64_t b0, std::int64_t b1) {
      const int o0 = int(2 * b0), o1 = std::min(g.o, int(2 * b1));
      for (int i = 0; i < gn; ++i) {
        const T* dyn = dy + std::size_t(n0 + i) * g.o * npos;
        if (db)
          for (int o = o0; o < o1; ++o) {
            const T* dyo = dyn + std::size_t(o) * npos;
            T s = 0;
            for (std::size_t k = 0; k < npos; ++k) s += dyo[k];
            db[o] += s;
          }
        if (dw) gemm_conv_dw(dyn, cols + std::size_t(i) * nr * npos, o0, o1, nr, npos, dw);
      }
    });
  }
}

template <class T>
void leaky_relu_forward(const T* x, std::int64_t n, T slope, T* y) {
  parallel_for(n, kElementGrain, [&](std::int64_t a, std::int64_t e) {
    for (std::int64_t i = a; i < e; ++i) y[i] = x[i] > T(0) ? x[i] : slope * x[i];
  });
}

template <class T>
void leaky_relu_backward(const T* x, std::int64_t n, T slope, const T* dy, T* dx) {
  parallel_for(n, kElementGrain, [&](std::int64_t a, std::int64_t e) {
    for (std::int64_t i = a; i < e; ++i) dx[i] = x[i] > T(0) ? dy[i] : slope * dy[i];
  });
}

template <class T>
void tanh_forward(const T* x, std::int64_t n, T* y) {
  for (std::int64_t i = 0; i < n; ++i) y[i] = std::tanh(x[i]);
}

template <class T>
void tanh_backward(const T* y, std::int64_t n, const T* dy, T* dx) {
  for (std::int64_t i = 0; i < n; ++i) dx[i] = dy[i] * (T(1) - y[i] * y[i]);
}

template <class T>
void layer_norm_forward(const T* x, int batch, int n, const T* gain, const T* bias, T eps, T* y) {
  for (int b = 0; b < batch; ++b) {
    const T* xb = x + std::size_t(b) * n;
    T* yb = y + std::size_t(b) * n;
    T mu = 0;
    for (int i = 0; i < n; ++i) mu += xb[i];
    mu /= T(n);
    T var = 0;
    for (int i = 0; i < n; ++i) var += (xb[i] - mu) * (xb[i] - mu);
    var /= T(n);
    const T rstd = T(1) / std::sqrt(var + eps);
    for (int i = 0; i < n; ++i) yb[i] = gain[i] * (xb[i] - mu) * rstd + bias[i];
  }
}

template <class T>
void layer_norm_backward(const T* x, int batch, int n, const T* gain, T eps, const T* dy, T* dx, T* dgain, T* dbias) {
  std::vector<T> xhat(static_cast<std::size_t>(n)), dxhat(static_cast<std::size_t>(n));
  for (int b = 0; b < batch; ++b) {
    const T* xb = x + std::size_t(b) * n;
    const T* dyb = dy + std::size_t(b) * n;
    T mu = 0;
    for (int i = 0; i < n; ++i) mu += xb[i];
    mu /= T(n);
    T var = 0;
    for (int i = 0; i < n; ++i) var += (xb[i] - mu) * (xb[i] - mu);
    var /= T(n);
    const T rstd = T(1) / std::sqrt(var + eps);
    T mean_d = 0, mean_dx = 0;
    for (int i = 0; i < n; ++i) {
      xhat[i] = (xb[i] - mu) * rstd;
      dxhat[i] = dyb[i] * gain[i];
      mean_d += dxhat[i];
      mean_dx += dxhat[i] * xhat[i];
      if (dgain) dgain[i] += dyb[i] * xhat[i];
      if (dbias) dbias[i] += dyb[i];
    }
    mean_d /= T(n);
    mean_dx /= T(n);
    if (dx) {
      T* dxb = dx + std::size_t(b) * n;
      for (int i = 0; i < n; ++i) dxb[i] = rstd * (dxhat[i] - mean_d - xhat[i] * mean_dx);
    }
  }
}

template <class T>
void concat_forward(const T* a, int na, const T* b, int nb, int batch, T* y) {
  for (int n = 0; n < batch; ++n) {
    T* yn = y + std::size_t(n) * (na + nb);
    std::copy(a + std::size_t(n) * na, a + std::size_t(n + 1) * na, yn);
    std::copy(b + std::size_t(n) * nb, b + std::size_t(n + 1) * nb, yn + na);
  }
}

template <class T>
void concat_backward(const T* dy, int na, int nb, int batch, T* da, T* db) {
  for (int n = 0; n < batch; ++n) {
    const T* dyn = dy + std::size_t(n) * (na + nb);
    if (da) std::copy(dyn, dyn + na, da + std::size_t(n) * na);
    if (db) std::copy(dyn + na, dyn + na + nb, db + std::size_t(n) * nb);
  }
}

namespace {
constexpr double kUnitEps = 1e-12;  // model.h: x = y / sqrt(|y|^2 + 1e-12)
}

template <class T>
void head_forward(const std::vector<HeadSegment>& segs, const T* x, int batch, int n, T* y) {
  for (int b = 0; b < batch; ++b) {
    const T* xb = x + std::size_t(b) * n;
    T* yb = y + std::size_t(b) * n;
    for (const HeadSegment& s : segs) {
      const T* xs = xb + s.offset;
      T* ys = yb + s.offset;
      switch (s.kind) {
        case HeadKind::kAffine:
          for (int i = 0; i < s.size; ++i) ys[i] = T(s.a[i]) + T(s.b[i]) * xs[i];
          break;
        case HeadKind::kTanhBox:
          for (int i = 0; i < s.size; ++i) ys[i] = T(s.a[i]) + (T(s.b[i]) - T(s.a[i])) * (std::tanh(xs[i]) + T(1)) * T(0.5);
          break;
        case HeadKind::kUnit: {
          T sq = T(kUnitEps);
          for (int i = 0; i < s.size; ++i) sq += xs[i] * xs[i];
          const T inv = T(1) / std::sqrt(sq);
          for (int i = 0; i < s.size; ++i) ys[i] = xs[i] * inv;
          break;
        }
      }
    }
  }
}

template <class T>
void head_backward(const std::vector<HeadSegment>& segs, const T* x, int batch, int n, const T* dy, T* dx) {
  for (int b = 0; b < batch; ++b) {
    const T* xb = x + std::size_t(b) * n;
    const T* dyb = dy + std::size_t(b) * n;
    T* dxb = dx + std::size_t(b) * n;
    for (const HeadSegment& s : segs) {
      const T* xs = xb + s.offset;
      const T* dys = dyb + s.offset;
      T* dxs = dxb + s.offset;
      switch (s.kind) {
        case HeadKind::kAffine:
          for (int i = 0; i < s.size; ++i) dxs[i] = T(s.b[i]) * dys[i];
          break;
        case HeadKind::kTanhBox:
          for (int i = 0; i < s.size; ++i) {
            const T t = std::tanh(xs[i]);
            dxs[i] = dys[i] * (T(s.b[i]) - T(s.a[i])) * T(0.5) * (T(1) - t * t);
          }
          break;
        case HeadKind::kUnit: {
          // y = x / r, r = sqrt(|x|^2 + e): dx = dy / r - x (x . dy) / r^3.
          T sq = T(kUnitEps), xdy = 0;
          for (int i = 0; i < s.size; ++i) sq += xs[i] * xs[i], xdy += xs[i] * dys[i];
          const T inv = T(1) / std::sqrt(sq);
          const T inv3 = inv * inv * inv;
          for (int i = 0; i < s.size; ++i) dxs[i] = dys[i] * inv - xs[i] * xdy * inv3;
          break;
        }
      }
    }
  }
}

template <class T>
T sum(const T* a, std::int64_t n) {
  T s = 0;
  for (std::int64_t i = 0; i < n; ++i) s += a[i];
  return s;
}

template <class T>
T mean(const T* a, std::int64_t n) {
  DGCS_CHECK(n > 0, "nn::mean of nothing");
  return sum(a, n) / T(n);
}

template <class T>
T mean_squared_error(const T* a, const T* b, std::int64_t n, T* da) {
  DGCS_CHECK(n > 0, "nn::mean_squared_error of nothing");
  T s = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    const T d = a[i] - b[i];
    s += d * d;
    if (da) da[i] = T(2) * d / T(n);
  }
  return s / T(n);
}

template <class T>
void adam_update(const dgcs::nn::AdamConfig& c, std::int64_t step, std::int64_t n, T* p, const T* g, T* m, T* v) {
  DGCS_CHECK(step >= 1, "adam_update: step counts from 1");
  const double bc1 = 1.0 - std::pow(c.beta1, double(step));
  const double bc2 = 1.0 - std::pow(c.beta2, double(step));
  const T b1 = T(c.beta1), b2 = T(c.beta2), eps = T(c.eps);
  const T step_size = T(c.lr / bc1), rbc2 = T(1.0 / std::sqrt(bc2));
  parallel_for(n, kElementGrain, [&](std::int64_t a, std::int64_t e) {
    for (std::int64_t i = a; i < e; ++i) {
      m[i] = b1 * m[i] + (T(1) - b1) * g[i];
      v[i] = b2 * v[i] + (T(1) - b2) * g[i] * g[i];
      p[i] -= step_size * m[i] / (std::sqrt(v[i]) * rbc2 + eps);
    }
  });
}

#define DGCS_NN_OPS_INSTANTIATE(T)                                                                                  \
  template void linear_forward<T>(const T*, int, int, int, const T*, const T*, T*);                                 \
  template void linear_backward<T>(const T*, int, int, int, const T*, const T*, T*, T*, T*);                        \
  template void conv2d_forward<T>(const Conv2dGeom&, const T*, int, const T*, const T*, T*);                        \
  template void conv2d_backward<T>(const Conv2dGeom&, const T*, int, const T*, const T*, T*, T*, T*);               \
  template void leaky_relu_forward<T>(const T*, std::int64_t, T, T*);                                               \
  template void leaky_relu_backward<T>(const T*, std::int64_t, T, const T*, T*);                                    \
  template void tanh_forward<T>(const T*, std::int64_t, T*);                                                        \
  template void tanh_backward<T>(const T*, std::int64_t, const T*, T*);                                             \
  template void layer_norm_forward<T>(const T*, int, int, const T*, const T*, T, T*);                               \
  template void layer_norm_backward<T>(const T*, int, int, const T*, T, const T*, T*, T*, T*);                      \
  template void concat_forward<T>(const T*, int, const T*, int, int, T*);                                           \
  template void concat_backward<T>(const T*, int, int, int, T*, T*);                                                \
  template void head_forward<T>(const std::vector<HeadSegment>&, const T*, int, int, T*);                           \
  template void head_backward<T>(const std::vector<HeadSegment>&, const T*, int, int, const T*, T*);                \
  template T sum<T>(const T*, std::int64_t);                                                                        \
  template T mean<T>(const T*, std::int64_t);                                                                       \
  template T mean_squared_error<T>(const T*, const T*, std::int64_t, T*);                                           \
  template void adam_update<T>(const dgcs::nn::AdamConfig&, std::int64_t, std::int64_t, T*, const T*, T*, T*);

DGCS_NN_OPS_INSTANTIATE(float)
DGCS_NN_OPS_INSTANTIATE(double)

}  // namespace dgcs::cpu::nn
