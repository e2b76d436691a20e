// The reference network ops: plain loops, one forward and one backward per op, templated on the
// scalar so that the gradient checks run them in double (instantiated for float and double).
// The float instances run their matrix products through register-tiled kernels
// (cpu/src/nn_gemm.cpp) that keep every sum in the loops' order: the same bits, faster.
// Threads (nn_parallel.h) over the batch or the output channels, each output element summed in
// one fixed order: the same bits for every thread count (docs/nn.md, "Threads and speed").
// Layouts: batches row-major [batch][...], images NCHW, weights as in dgcs/nn/model.h.
// Backward conventions: a `dx` output is overwritten; parameter gradients (`dw`, `db`, ...) are
// accumulated (+=) so that several passes can add into one buffer; any of them may be nullptr
// to skip it.
#pragma once

#include <cstdint>
#include <vector>

#include "dgcs/nn/model.h"
#include "dgcs/nn/train_config.h"

namespace dgcs::cpu::nn {

using dgcs::nn::HeadSegment;

// y[n][o] = b[o] + sum_i w[o][i] x[n][i].  x: batch x in, w: out x in, b: out (nullable: 0), y: batch x out.
template <class T> void linear_forward(const T* x, int batch, int in, int out, const T* w, const T* b, T* y);
template <class T> void linear_backward(const T* x, int batch, int in, int out, const T* w, const T* dy, T* dx, T* dw, T* db);

// 2-D cross-correlation with zero padding, as torch.nn.Conv2d:
// y[n][o][i][j] = b[o] + sum_{c,p,q} w[o][c][p][q] x[n][c][i s - pad + p][j s - pad + q].
struct Conv2dGeom {
  int c = 0, h = 0, w = 0;        // input channels, height, width
  int o = 0, k = 0, stride = 1, pad = 0;
  int ho() const { return (h + 2 * pad - k) / stride + 1; }
  int wo() const { return (w + 2 * pad - k) / stride + 1; }
};
// x: batch x c x h x w, w: o x c x k x k, b: o (nullable), y: batch x o x ho x wo.
template <class T> void conv2d_forward(const Conv2dGeom& g, const T* x, int batch, const T* w, const T* b, T* y);
template <class T> void conv2d_backward(const Conv2dGeom& g, const T* x, int batch, const T* w, const T* dy, T* dx, T* dw, T* db);

// y = x > 0 ? x : slope x (slope 0: ReLU). The derivative at x = 0 is taken as slope.
template <class T> void leaky_relu_forward(const T* x, std::int64_t n, T slope, T* y);
template <class T> void leaky_relu_backward(const T* x, std::int64_t n, T slope, const T* dy, T* dx);

// y = tanh(x); the backward takes the forward's output y: dx = dy (1 - y^2).
template <class T> void tanh_forward(const T* x, std::int64_t n, T* y);
template <class T> void tanh_backward(const T* y, std::int64_t n, const T* dy, T* dx);

// Per row of n features: y = gain (x - mean) / sqrt(var + eps) + bias (var: the biased variance).
template <class T> void layer_norm_forward(const T* x, int batch, int n, const T* gain, const T* bias, T eps, T* y);
template <class T> void layer_norm_backward(const T* x, int batch, int n, const T* gain, T eps, const T* dy, T* dx, T* dgain, T* dbias);

// y[n] = [a[n], b[n]] (rows of na and nb features); the backward splits dy (da, db overwritten, nullable).
template <class T> void concat_forward(const T* a, int na, const T* b, int nb, int batch, T* y);
template <class T> void concat_backward(const T* dy, int na, int nb, int batch, T* da, T* db);

// The generator's output head (model.h HeadSegment): x: batch x n -> y: batch x n.
template <class T> void head_forward(const std::vector<HeadSegment>& segs, const T* x, int batch, int n, T* y);
template <class T> void head_backward(const std::vector<HeadSegment>& segs, const T* x, int batch, int n, const T* dy, T* dx);

// Reductions: sum, mean, and the mean squared error mean_i (a_i - b_i)^2 with its gradient
// with respect to a (da = 2 (a - b) / n; overwritten, nullable).
template <class T> T sum(const T* a, std::int64_t n);
template <class T> T mean(const T* a, std::int64_t n);
template <class T> T mean_squared_error(const T* a, const T* b, std::int64_t n, T* da);

// One Adam step (dgcs/nn/train_config.h for the formula) on n parameters; `step` is t after the
// increment (1 for the first step). Bias corrections in double.
template <class T>
void adam_update(const dgcs::nn::AdamConfig& c, std::int64_t step, std::int64_t n, T* p, const T* g, T* m, T* v);

}  // namespace dgcs::cpu::nn
