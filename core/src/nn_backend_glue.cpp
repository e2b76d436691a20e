// The host defaults of NnBackend's glue ops (dgcs/nn/nn_backend.h): download, compute, upload.
// Correct on every backend (the CUDA backend inherits them until it has kernels of its own).
#include <cstddef>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/nn/nn_backend.h"

namespace dgcs::nn {

namespace {
// The bytes spanned by `rows` rows of `cols` values at `stride` floats apart.
std::size_t span(int rows, int cols, int stride) { return rows > 0 ? (std::size_t(rows - 1) * std::size_t(stride) + std::size_t(cols)) : 0; }
}  // namespace

void NnBackend::axpby_columns(int rows, int cols, float a, const float* src, int src_stride, float b, float* dst, int dst_stride,
                              Stream st) {
  DGCS_CHECK(rows >= 0 && cols >= 0 && src_stride >= cols && dst_stride >= cols,
             "axpby_columns: rows, cols >= 0 and strides >= cols needed");
  if (rows == 0 || cols == 0) return;
  std::vector<float> s(span(rows, cols, src_stride)), d(span(rows, cols, dst_stride));
  download(s.data(), src, s.size() * sizeof(float), st);
  download(d.data(), dst, d.size() * sizeof(float), st);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      float& y = d[std::size_t(r) * std::size_t(dst_stride) + std::size_t(c)];
      const float x = s[std::size_t(r) * std::size_t(src_stride) + std::size_t(c)];
      y = b == 0.f ? a * x : a * x + b * y;
    }
  upload(dst, d.data(), d.size() * sizeof(float), st);
  synchronize(st);
}

void NnBackend::mean_column(int n, const float* x, int stride, float a, float* out, Stream st) {
  DGCS_CHECK(n >= 1 && stride >= 1, "mean_column: n >= 1 and stride >= 1 needed");
  std::vector<float> h(span(n, 1, stride));
  download(h.data(), x, h.size() * sizeof(float), st);
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += double(h[std::size_t(i) * std::size_t(stride)]);
  const float v = float(double(a) * sum / double(n));
  upload(out, &v, sizeof v, st);
  synchronize(st);
}

}  // namespace dgcs::nn
